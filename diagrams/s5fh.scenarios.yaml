# Table II of "Synergy-based Control of Underactuated Anthropomorphic Hands"
# (Ficuciello et al.), §V, on the simulated S5FH: one scenario per grasp
# type. `drake-synergy table2` runs each with both laws (centroid,
# centroid_quality). Fields: drake_synergy.experiments.ficuciello.scenarios.S5fhGraspScenario;
# keys starting with "_" are shared settings, not scenarios.
#
# Common to every grasp (the paper uses the same thresholds for every grasp;
# here every gain is shared):
# * the hand starts open (m = 0, §IV-A), palm facing down; a set-point ramp
#   of 3 rad/s per motor takes the servos to the CLIK's references, which
#   start at the synergy home (thumb flexion 3.1 rad away from m = 0: a
#   step would saturate the motors and trip every current threshold);
# * the object waits on a stand (gravity cancelled, 300 N/m spring) that is
#   removed at 1.5 s; the run ends 1 s later;
# * position: empty position_in_palm = the rule of
#   s5fh_experiment.stand_position: the pre-shape's employed fingertips
#   (x_d) sink preshape_depth = 5 mm into the object, the thumb's tip
#   touches it (thumb_depth 0, weighted 10x: the synergies barely move the
#   thumb, which is the fingers' only opposition), least squares; kept 5 mm
#   off the open hand;
# * size: the object's scale is the one for which that rule holds at every
#   employed fingertip (least-squares sphere/cylinder fit to the pre-shape,
#   consistent with the pre-shape its size selects), within the catalogue's
#   shape for the grasp (urdf/objects/README.md).

_clik: &clik
  # The gains of the closed-loop CLIK example of tests/test_s5fh_control.py:
  # k delta^2 ~ 17 1/s (delta ~ 0.075 m/rad), far below the stability
  # bound 1/(T delta^2) ~ 1.8e5 and slow enough for the servos; a 1 cm
  # closing step; a 5 mm quality step, refreshed every 20 ms; thresholds at
  # half of each motor's current limit (~5 N at a fingertip).
  k: 3000.0
  alpha_c: 0.01
  alpha_q: -0.005
  period: 0.001
  quality_period: 0.02
  threshold_fraction: 0.5

bipodal:
  grasp_type: bipodal
  # R = 11.3 mm: the ball that pinch_r10mm's thumb and index tips (35.6 mm
  # apart) hold with the index 5 mm deep (library size 11.5 mm).
  object: { name: small_sphere, scale: 0.906 }
  clik: *clik

tripodal:
  grasp_type: tripodal
  # R = 15.8 mm, sized for tripod_r15mm's thumb and index: its middle
  # fingertip lies far outside any sphere the other two hold (the three
  # tip centres are nearly in line, 68 mm from thumb to middle, and the
  # smallest sphere through them has R = 44 mm), so the middle is not fitted.
  object: { name: small_sphere, scale: 1.264 }
  clik: *clik

sphere_five_finger:
  grasp_type: sphere_five_finger
  # R = 38.5 mm selects sphere_r35mm. No size is consistent with its own
  # pre-shape: sphere_r30mm's five tips fit R = 38.5 mm, sphere_r35mm's fit
  # R = 36.6 mm (its fingertips sink ~7 mm instead of 5).
  object: { name: ball, scale: 1.1 }
  clik: *clik

cylinder_five_finger:
  grasp_type: cylinder_five_finger
  # A can standing along the palm normal (cylinder_normal, the library's
  # lid grasp), R = 19.9 mm, L = 79 mm: cylinder_normal_r20mm's five tips
  # fit it. Across the palm (cylinder_across), the thumb, which sweeps in a
  # plane parallel to the palm from the open hand, meets the end face
  # before the side, and the fitted cylinders are 0.15 m long.
  object: { name: cylinder, scale: 0.662 }
  clik: *clik

lateral:
  grasp_type: lateral
  # A plate with its normal along the palm x axis, between the thumb pad and
  # the radial side of the curled index: 2.5 mm thick (38 x 51 mm), the
  # thickness lateral_h1mm's two tips fit (the library's thinnest plate).
  object: { name: plate, scale: 0.636, rpy_deg: [0.0, 90.0, 0.0] }
  clik: *clik
