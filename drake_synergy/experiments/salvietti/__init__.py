"""Salvietti et al.'s experiment: the DLR Hand II grasps and moves a ball through
the virtual sphere and the s-IPC (scenarios, diagram, runs, trials, passivity,
Figs. 6-7)."""
