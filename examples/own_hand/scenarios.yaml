# Paper 1's grasp (synergy 1) and manipulation (synergy 2) on two hands that
# ship in package wheels, imported as the README's "Your own hand" shows:
#
#   drake-synergy import-hand <gymnasium_robotics>/envs/assets/hand/reach.xml \
#       --out examples/own_hand/hands --name shadow_hand
#   drake-synergy import-hand <example-robot-data>/.../allegro_right_hand.urdf \
#       --out examples/own_hand/hands --name allegro_hand
#
# (tests/test_own_hand.py does this in a temporary folder). The s-IPC gains,
# alpha, the preload rule and the control rate are the DLR Hand II's
# (diagrams/sipc.scenarios.yaml); the start posture and the ball's place come
# from the generic grasp start (printed when a scenario loads); the palm
# faces down, so a ball that is not held falls away from the hand.
# Fields: drake_synergy.experiments.salvietti.scenario_fields.Scenario.

# The Shadow hand (gymnasium-robotics, MJCF): Fig. 6's grasp with the DLR's
# timing: synergy 1 ramps from 0.2 s to 1.2 s, the support lets go at 1.5 s.
# The ball at 0.9 scale (63 mm): the Shadow is a human-sized hand, and around
# the 70 mm ball its little and ring fingers' middle links touch the ball
# before their tips, pushing it out of the palm; the synergy-2 swing then
# loses it (README, "Your own hand").
shadow_grasp: &shadow_grasp
  hand: hands/shadow_hand.yaml
  palm_down: true
  X_WP:
    translation: [0.0, 0.0, 0.3]
  object:
    name: ball
    scale: 0.9
  profile: !Ramp
    start_time: 0.2
    duration: 1.0
    start: [0.0, 0.0]
    end: [1.0, 0.0]
  controller: !Sipc
    params:
      K_t: [1000.0, 1000.0, 1000.0]
      K_r: [0.05, 0.05, 0.05]
      K_hc: [300.0]
      damping_period: 0.02
    alpha: 0.2
    preload_to_contact: true
  control_period: 0.004
  support_release_time: 1.5
  duration: 3.0

# The control case: no synergy, so no grip (the ball must fall).
shadow_no_synergy:
  <<: *shadow_grasp
  profile: !Ramp
    start_time: 0.2
    duration: 1.0
    start: [0.0, 0.0]
    end: [0.0, 0.0]

# Fig. 7: the grasp, then synergy 2 swings (the DLR's knots).
shadow_manipulation:
  <<: *shadow_grasp
  profile: !Knots
    times: [0.0, 0.2, 1.2, 2.0, 2.75, 3.5, 4.25, 5.0]
    values: [[0, 0], [0, 0], [1, 0], [1, 0], [1, 0.3], [1, -0.3], [1, 0.3], [1, 0]]
    interpolation: cubic
  duration: 5.5

# The paper's baseline on the Shadow: eq. (5) + joint impedance.
shadow_joint_mapping:
  <<: *shadow_grasp
  controller: !JointMapping
    kp: 3.0
    kd: 0.05
    preload_to_contact: true

# The Allegro hand (example-robot-data, URDF). Its model's joint damping
# (3-10 N m s/rad) against the s-IPC's K_hc = 300 N/m gives the tips a
# closing time constant of 2.5-5 s: with the DLR's 1 s ramp and release at
# 1.5 s they have not closed by the release. The same ramp, four times
# slower, and the release after it.
allegro_grasp: &allegro_grasp
  <<: *shadow_grasp
  hand: hands/allegro_hand.yaml
  object:
    name: ball
  profile: !Ramp
    start_time: 0.2
    duration: 4.0
    start: [0.0, 0.0]
    end: [1.0, 0.0]
  support_release_time: 8.0
  duration: 10.0

allegro_no_synergy:
  <<: *allegro_grasp
  profile: !Ramp
    start_time: 0.2
    duration: 4.0
    start: [0.0, 0.0]
    end: [0.0, 0.0]

# The DLR's knots, four times slower.
allegro_manipulation:
  <<: *allegro_grasp
  profile: !Knots
    times: [0.0, 0.2, 4.2, 8.5, 11.5, 14.5, 17.5, 20.5]
    values: [[0, 0], [0, 0], [1, 0], [1, 0], [1, 0.3], [1, -0.3], [1, 0.3], [1, 0]]
    interpolation: cubic
  duration: 21.5

allegro_joint_mapping:
  <<: *allegro_grasp
  controller: !JointMapping
    kp: 3.0
    kd: 0.05
    preload_to_contact: true
