"""Grasp analysis in SynGrasp conventions: grasp matrix G, soft-synergy internal
forces (Prattichizzo et al. 2013), the force-closure cost V and its minimum V*."""
