# The paradigmatic human hand (fingers along +y, flexing towards -z) and the
# ball below its palm.
directives:
- add_model:
    name: paradigmatic_hand
    file: package://drake_synergy/paradigmatic_hand/paradigmatic_hand.urdf
- add_weld:
    parent: world
    child: paradigmatic_hand::palm
- add_model:
    name: ball
    file: package://drake_synergy/objects/ball.sdf
    default_free_body_pose:
      ball:
        translation: [-0.01, 0.11, -0.05]
