# The SCHUNK 5-finger hand (20 joints, one actuated leader per motor): its hand description (fields: drake_synergy/hands/hand_description.py).
# Numbers from the model's own README (urdf/schunk_s5fh/README.md); the tip frames and
# couplings are the URDF's (<frame>, <mimic>), checked by tests/test_hand_descriptions.py.
name: schunk_s5fh
model: schunk_s5fh.urdf
palm: palm
# R_rh (the mapping's palm alignment) follows from these: the fingers point along the palm's +y and flex towards its +z.
palm_normal: [0.0, 0.0, 1.0]
finger_direction: [0.0, 1.0, 0.0]
fingers:
  - name: thumb
    tip_body: thumb_dip_link
    tip_offset: [0.02, 0.0, 0.0]
    contact_radius: 0.009
  - name: index
    tip_body: index_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.009
  - name: middle
    tip_body: middle_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.009
  - name: ring
    tip_body: ring_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.009
  - name: little
    tip_body: little_dip_link
    tip_offset: [0.015, 0.0, 0.0]
    contact_radius: 0.009
joints:
  - thumb_opposition
  - thumb_cmc
  - thumb_mcp
  - thumb_dip
  - index_spread
  - index_mcp
  - index_pip
  - index_dip
  - middle_mcp
  - middle_pip
  - middle_dip
  - palm
  - ring_spread
  - ring_mcp
  - ring_pip
  - ring_dip
  - little_spread
  - little_mcp
  - little_pip
  - little_dip
actuated:
  - thumb_opposition
  - thumb_cmc
  - index_spread
  - index_mcp
  - index_pip
  - middle_mcp
  - middle_pip
  - ring_mcp
  - little_mcp
couplings:
  - {follower: thumb_mcp, leader: thumb_cmc, multiplier: 1.0, offset: 0.0}
  - {follower: thumb_dip, leader: thumb_cmc, multiplier: 1.44827586206897, offset: 0.0}
  - {follower: index_dip, leader: index_pip, multiplier: 1.04081632653061, offset: 0.0}
  - {follower: middle_dip, leader: middle_pip, multiplier: 1.04081632653061, offset: 0.0}
  - {follower: palm, leader: thumb_opposition, multiplier: 1.0, offset: 0.0}
  - {follower: ring_spread, leader: index_spread, multiplier: 1.0, offset: 0.0}
  - {follower: ring_pip, leader: ring_mcp, multiplier: 1.38461538461538, offset: 0.0}
  - {follower: ring_dip, leader: ring_mcp, multiplier: 1.46153846153846, offset: 0.0}
  - {follower: little_spread, leader: index_spread, multiplier: 2.0, offset: 0.0}
  - {follower: little_pip, leader: little_mcp, multiplier: 1.38461538461538, offset: 0.0}
  - {follower: little_dip, leader: little_mcp, multiplier: 1.46153846153846, offset: 0.0}
# The joints that close a finger (a grasp's closing preload).
flexion_joints:
  - thumb_cmc
  - index_mcp
  - index_pip
  - middle_mcp
  - middle_pip
  - ring_mcp
  - little_mcp
# The shipped models keep contacts between their own links (Drake filters
# only parent-child pairs).
self_collisions: true
