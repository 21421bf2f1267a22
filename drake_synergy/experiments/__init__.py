"""The papers' experiments: scenarios, diagram builders, runs, trials and figures,
one folder per paper (salvietti/: Figs. 6-7; ficuciello/: Table II, Figs. 7, 9-12)."""
