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
# * the set-point ramp's rate is scaled to each motor's travel to the
#   pre-shape (reference_rate_scaling: travel), so that the thumb does not
#   arrive last;
# * the object waits on a near-rigid stand (§V: "held up by supports
#   appropriate to the grasp ... always disposed in the same position"; the
#   object's joint locked, support_kind: lock) that is released once every employed
#   finger has a frozen motor, or at 1.5 s if some never do
#   (support_release: frozen); the run ends 1 s after the release, the CLIK
#   running on meanwhile (hold: clik; `table2 --set hold=references` holds
#   every reference from the release on instead: the hold's control case,
#   benchmarks/ficuciello_table2_results.md);
# * pre-shape: the library grasp's sigma refitted to its employed
#   fingertips within the synergy subspace (preshape_fit: fingertips);
# * pose (placement, not a gain): empty position_in_palm = the rule of
#   experiments.ficuciello.placement.stand_pose, fixed before any V* was
#   looked at: every employed fingertip sphere of the pre-shape x_d lies
#   inside the object by a depth in object.preshape_depth_range = 2-6 mm
#   (least squares about the range's middle over the object's position and,
#   only where a translation cannot meet the range, a small turn from its
#   orientation), the open hand 1 mm clear of it. `drake-synergy table2`
#   prints the depths (JSON: preshape_depths_mm);
# * the gradient's quality model (clik.quality_contacts): the fingertips
#   with normals towards their centroid, proprioceptive as §III says;
#   `table2 --set clik.quality_contacts=pads` (the fingertip pads' normals)
#   or `clik.quality_contacts=object` (the known object) for the
#   alternatives. Each descends V with Table II's E_s = E S_m S_s and w = 0;
# * size (a rule, not a scan): the object's size is the size of the object
#   of the library grasp the scenario's pre-shape comes from, mapped to the
#   S5FH (PreshapeEntry.size, the centre-to-surface distance: a sphere's or
#   cylinder's radius, a plate's half thickness): scale = entry size /
#   catalogue size (urdf/objects/README.md). The scale therefore selects
#   that same entry (tests/test_s5fh_object_quality.py checks both).

_clik: &clik
  # The CLIK's fields: drake_synergy.systems.S5fhClikConfig (the same
  # config a diagram of one's own passes to S5fhSynergyClik); those not
  # given here keep its defaults. The gains of the closed-loop CLIK example of tests/test_s5fh_control.py:
  # k delta^2 ~ 17 1/s (delta ~ 0.075 m/rad), far below the stability
  # bound 1/(T delta^2) ~ 1.8e5 and slow enough for the servos; a 1 cm
  # closing step; a 20 mm quality step (the paper's alpha_q "chosen
  # experimentally": benchmarks/investigations/ficuciello_alpha_q_sweep.py's rule on the
  # tripodal grasp, one value for every grasp), refreshed every 20 ms;
  # thresholds at half of each motor's current limit (~5 N at a fingertip).
  k: 3000.0
  alpha_c: 0.01
  alpha_q: -0.02
  period: 0.001
  quality_period: 0.02
  threshold_fraction: 0.5

bipodal:
  grasp_type: bipodal
  # pinch_r10mm: R = 11.47 mm (small_sphere R = 12.5 mm).
  object: { name: small_sphere, scale: 0.9174 }
  clik: *clik

tripodal:
  grasp_type: tripodal
  # tripod_r15mm: R = 17.2 mm (small_sphere R = 12.5 mm).
  object: { name: small_sphere, scale: 1.3761 }
  clik: *clik

sphere_five_finger:
  grasp_type: sphere_five_finger
  # sphere_r30mm: R = 34.4 mm (ball R = 35 mm).
  object: { name: ball, scale: 0.9829 }
  clik: *clik

cylinder_five_finger:
  grasp_type: cylinder_five_finger
  # A can standing along the palm normal (cylinder_normal, the library's
  # lid grasp): cylinder_normal_r20mm, R = 22.93 mm, L = 92 mm (cylinder
  # R = 30 mm, L = 120 mm). Across the palm (cylinder_across), the thumb,
  # which sweeps in a plane parallel to the palm from the open hand, meets
  # the end face before the side.
  object: { name: cylinder, scale: 0.7645 }
  clik: *clik

lateral:
  grasp_type: lateral
  # A plate with its normal along the palm x axis, between the thumb pad and
  # the radial side of the curled index: lateral_h1mm, 2.29 mm thick
  # (plate 4 mm; 34 x 46 mm).
  object:
    { name: plate, scale: 0.5734, rpy_deg: [0.0, 90.0, 0.0] }
  clik: *clik
