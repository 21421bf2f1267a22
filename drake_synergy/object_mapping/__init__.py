"""Salvietti et al. (paper 1) maths: the virtual sphere and its twist (eqs. 1-3, 7),
the joint-space mapping (eq. 5), and the s-IPC frame, potentials and damping
(eqs. 6-11)."""
