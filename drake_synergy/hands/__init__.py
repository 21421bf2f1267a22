"""The hands and objects: model lookup (package.xml, HandSpec, add_hand/add_object),
the kinematic chains that write urdf/, and fingertip kinematics (J_h, coupling S_m)."""
