"""Postural synergies: the SynergyBasis (q = q̄ + S z) with its loaders and PCA,
activation profiles z(t), and the human grasp set behind the default synergies."""
