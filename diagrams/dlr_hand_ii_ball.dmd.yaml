# The DLR Hand II (palm at the world origin) and the 35 mm ball in front of
# its fingers, where the opposing thumb and the middle finger close on it.
directives:
- add_model:
    name: dlr_hand_ii
    file: package://drake_synergy/dlr_hand_ii/dlr_hand_ii.urdf
- add_weld:
    parent: world
    child: dlr_hand_ii::palm
- add_model:
    name: ball
    file: package://drake_synergy/objects/ball.sdf
    default_free_body_pose:
      ball:
        translation: [0.0, 0.0924, 0.074]
