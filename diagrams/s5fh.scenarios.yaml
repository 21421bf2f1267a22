bipodal:
  grasp_type: bipodal
  object: { name: small_sphere, scale: 1.0 }

tripodal:
  grasp_type: tripodal
  object: { name: small_sphere, scale: 1.3 }

sphere_five_finger:
  grasp_type: sphere_five_finger
  object: { name: ball, scale: 0.75 }

cylinder_five_finger:
  grasp_type: cylinder_five_finger
  object: { name: cylinder, scale: 0.6, rpy_deg: [0.0, 90.0, 0.0] }

lateral:
  grasp_type: lateral
  object: { name: plate, scale: 0.6, rpy_deg: [0.0, 90.0, 0.0] }
