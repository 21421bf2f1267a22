# The SCHUNK S5FH (palm base frame at the world origin; fingers along +y,
# flexing towards +z) and the cylinder lying across its palm.
directives:
- add_model:
    name: schunk_s5fh
    file: package://drake_synergy/schunk_s5fh/schunk_s5fh.urdf
- add_weld:
    parent: world
    child: schunk_s5fh::palm
- add_model:
    name: cylinder
    file: package://drake_synergy/objects/cylinder.sdf
    default_free_body_pose:
      cylinder:
        translation: [0.0, 0.09, 0.05]
        rotation: !Rpy { deg: [0.0, 90.0, 0.0] }
