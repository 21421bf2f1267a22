"""Ficuciello et al. (paper 2) maths on the SCHUNK S5FH: motor coupling S_m and
currents, the synergy subspace and grasp library, CLIK corrections (eqs. 2-3)
and quality (eqs. 4-8)."""
