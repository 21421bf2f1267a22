"""Ficuciello et al.'s experiment: the S5FH grasps of Table II under the centroid
and centroid + quality laws (scenarios, placement, runs, measurement, figures)."""
