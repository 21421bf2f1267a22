"""drake_synergy: synergy-based control of robot hands as Drake systems.

Layers, imports one way: maths (plain functions on arrays) → systems
(LeafSystems) → experiments (scenarios, diagrams, runs, figures) → apps.

    hands/           models, hand and object definitions, kinematics
    synergies/       synergy bases, PCA, activation profiles, human grasp set
    grasp/           grasp matrix, internal forces, force-closure cost, V*
    object_mapping/  Salvietti et al.: virtual sphere, eq. (5), s-IPC maths
    s5fh/            Ficuciello et al.: S5FH motors, synergy CLIK, quality
    systems/         the LeafSystems (re-exported by drake_synergy.systems)
    experiments/     salvietti/ and ficuciello/: the papers' experiments
    checks, replay, figures: shared by every layer
    jit, linalg_kernels: the compiled kernels (numba) and their linear algebra
"""
