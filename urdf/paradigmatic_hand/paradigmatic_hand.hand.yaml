# The paradigmatic human hand of the synergy literature (20 joints): its hand description (fields: drake_synergy/hands/hand_description.py).
# Numbers from the model's own README (urdf/paradigmatic_hand/README.md); the tip frames and
# couplings are the URDF's (<frame>, <mimic>), checked by tests/test_hand_descriptions.py.
name: paradigmatic_hand
model: paradigmatic_hand.urdf
palm: palm
# R_rh (the mapping's palm alignment) follows from these: the fingers point along the palm's +y and flex towards its -z.
palm_normal: [0.0, 0.0, -1.0]
finger_direction: [0.0, 1.0, 0.0]
fingers:
  - name: thumb
    tip_body: thumb_4_link
    tip_offset: [0.01, 0.0, 0.0]
    contact_radius: 0.008
  - name: index
    tip_body: index_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.008
  - name: middle
    tip_body: middle_dip_link
    tip_offset: [0.017, 0.0, 0.0]
    contact_radius: 0.008
  - name: ring
    tip_body: ring_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.008
  - name: little
    tip_body: little_dip_link
    tip_offset: [0.01, 0.0, 0.0]
    contact_radius: 0.008
joints:
  - thumb_1
  - thumb_2
  - thumb_3
  - thumb_4
  - index_abd
  - index_mcp
  - index_pip
  - index_dip
  - middle_abd
  - middle_mcp
  - middle_pip
  - middle_dip
  - ring_abd
  - ring_mcp
  - ring_pip
  - ring_dip
  - little_abd
  - little_mcp
  - little_pip
  - little_dip
# Empty: the model's own (its 20 <transmission>s; the paradigmatic hand is
# used kinematically, its joints are never driven).
actuated: []
couplings: []
# The joints that close a finger (a grasp's closing preload).
flexion_joints:
  - index_mcp
  - index_pip
  - middle_mcp
  - middle_pip
  - ring_mcp
  - ring_pip
  - little_mcp
  - little_pip
# The shipped models keep contacts between their own links (Drake filters
# only parent-child pairs).
self_collisions: true
