# Salvietti et al. §V: synergies of the paradigmatic hand → virtual sphere → the
# DLR Hand II grasping and manipulating a 35 mm ball. The palm faces down
# (fingers horizontal), so a ball that is not held falls away from the hand.
# Fields: drake_synergy.experiments.salvietti.scenario_fields.Scenario.

# The grasp of Fig. 6: only synergy 1 is activated; the ball rests on a
# support (its gravity cancelled) until the grasp has closed, then it is
# released and must stay held.
sipc_ball_grasp: &sipc_ball_grasp
  hand: dlr_hand_ii
  X_WP:
    translation: [0.0, 0.0, 0.3]
    rotation: !Rpy { deg: [-90.0, 0.0, 0.0] }
  # abd, prox, med of thumb, index, middle, ring: every fingertip 8 mm
  # from the ball, their centroid at the ball centre.
  initial_positions: [0.0, 0.061, 0.567, 0.138, 0.231, 1.094, 0.0, -0.048, 0.679, -0.138, 0.231, 1.094]
  object:
    name: ball
    position_in_palm: [0.0, 0.0924, 0.074]
  profile: !Ramp
    start_time: 0.2
    duration: 1.0
    start: [0.0, 0.0]
    end: [1.0, 0.0]
  controller: !Sipc
    # A stiff object-position spring tracks the sphere; a soft rotational
    # one keeps a finger that loses contact from twisting the grasp.
    params:
      K_t: [1000.0, 1000.0, 1000.0]
      K_r: [0.05, 0.05, 0.05]
      K_hc: [300.0]
      # D refreshed at 50 Hz (a held D is still positive definite).
      damping_period: 0.02
    # Eq. (11) as l_i = l_i(0) + alpha l_off,i rho, rho the integral of the
    # human sphere's r_h dot / r_h (eq. (3)): synergy 1 shrinks the sphere
    # (rho = -0.131 at z1 = 1), shortening every spring by ~1.4 mm; with
    # eq. (4)'s motion towards the palm this is the whole grip.
    alpha: 0.2
    # The springs start with each tip at contact (its 7.5-8.1 mm gap to the
    # ball taken off its rest length) and zero force: no squeeze that does
    # not come from the synergy.
    preload_to_contact: true
  # The hand's control loop runs at 250 Hz (sample and hold).
  control_period: 0.004
  support_release_time: 1.5
  duration: 3.0

# Fig. 7: synergy 1 closes the grasp and is then held constant while
# synergy 2 swings; the ball follows the s-IPC object frame. The default
# scenario (grasp, then manipulate).
sipc_ball_manipulation: &sipc_ball_manipulation
  <<: *sipc_ball_grasp
  profile: !Knots
    times: [0.0, 0.2, 1.2, 2.0, 2.75, 3.5, 4.25, 5.0]
    values: [[0, 0], [0, 0], [1, 0], [1, 0], [1, 0.3], [1, -0.3], [1, 0.3], [1, 0]]
    interpolation: cubic
  duration: 5.5

# The paper's baseline on the same task: eq. (5) joint-space mapping with a
# joint impedance controller.
joint_mapping_ball_grasp: &joint_mapping_ball_grasp
  <<: *sipc_ball_grasp
  controller: !JointMapping
    kp: 3.0
    kd: 0.05
    # Like the s-IPC: the joint references start with each fingertip at
    # contact (the least joint change that closes its 7.5-8.1 mm gap), so
    # the grip comes from the mapped synergy. (The former fixed 0.15 rad on
    # every flexion joint put the thumb's and middle finger's references
    # ~25 mm inside the ball and moved the index and ring fingers away;
    # `--set controller.preload_to_contact=false` restores it.)
    preload_to_contact: true

# The grasp, with the index finger losing its actuation at t = 2 s (a limp
# finger, not the paper's still-controlled one). With the grip coming from
# the synergy alone (2.2 N) the s-IPC drops the ball; the joint mapping,
# squeezing 19 N, keeps it in 13 of 20 paired variants. At a matched grip
# neither keeps a limp finger's grasp (drake-synergy robustness, README).
sipc_ball_grasp_contact_loss:
  <<: *sipc_ball_grasp
  contact_loss:
    finger: index
    time: 2.0
  duration: 3.5

# The baseline's grasp, with the index finger losing its actuation at t = 2 s.
joint_mapping_ball_grasp_contact_loss:
  <<: *joint_mapping_ball_grasp
  contact_loss:
    finger: index
    time: 2.0
  duration: 3.5

# The robustness table's task (drake-synergy robustness): the grasp of
# Fig. 6, released at 1.5 s, then one swing of synergy 2 (the paper's
# manipulation) while a perturbation strikes at 2.0-2.5 s. The ball must
# stay held and follow the mapped motion. Unperturbed, the s-IPC keeps it
# in 19 of 20 variants; with a finger pulled off the ball, in 8 of 20 at
# this grip and 20 of 20 at alpha = 0.6 (README).
sipc_ball_hold_and_swing: &sipc_ball_hold_and_swing
  <<: *sipc_ball_grasp
  profile: !Knots
    times: [0.0, 0.2, 1.2, 2.0, 2.5, 3.0, 3.5]
    values: [[0, 0], [0, 0], [1, 0], [1, 0], [1, 0.3], [1, -0.3], [1, 0]]
    # Local: a perturbation of the swing (drake-synergy robustness's
    # "reach") leaves the profile before 2.0 s as it is.
    interpolation: pchip
  duration: 4.0

# The baseline on the same task. Preloaded only to contact it squeezes
# ~25 N; at the s-IPC's grip (controller.contact_preload ~ -0.21 rad,
# robustness.match_grip) its swing loses the ball in 17 of 20 variants.
joint_mapping_ball_hold_and_swing:
  <<: *sipc_ball_hold_and_swing
  controller: !JointMapping
    kp: 3.0
    kd: 0.05
    preload_to_contact: true
