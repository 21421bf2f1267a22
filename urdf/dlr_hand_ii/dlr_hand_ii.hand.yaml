# The DLR Hand II (4 fingers, 12 actuated joints, distal joints coupled 1:1): its hand description (fields: drake_synergy/hands/hand_description.py).
# Numbers from the model's own README (urdf/dlr_hand_ii/README.md); the tip frames and
# couplings are the URDF's (<frame>, <mimic>), checked by tests/test_hand_descriptions.py.
name: dlr_hand_ii
model: dlr_hand_ii.urdf
palm: palm
# R_rh (the mapping's palm alignment) follows from these: the fingers point along the palm's +z and flex towards its +y.
palm_normal: [0.0, 1.0, 0.0]
finger_direction: [0.0, 0.0, 1.0]
fingers:
  - name: thumb
    tip_body: thumb_dist_link
    tip_offset: [0.0, 0.0, 0.04]
    contact_radius: 0.012
  - name: index
    tip_body: index_dist_link
    tip_offset: [0.0, 0.0, 0.04]
    contact_radius: 0.012
  - name: middle
    tip_body: middle_dist_link
    tip_offset: [0.0, 0.0, 0.04]
    contact_radius: 0.012
  - name: ring
    tip_body: ring_dist_link
    tip_offset: [0.0, 0.0, 0.04]
    contact_radius: 0.012
joints:
  - thumb_abd
  - thumb_prox
  - thumb_med
  - thumb_dist
  - index_abd
  - index_prox
  - index_med
  - index_dist
  - middle_abd
  - middle_prox
  - middle_med
  - middle_dist
  - ring_abd
  - ring_prox
  - ring_med
  - ring_dist
actuated:
  - thumb_abd
  - thumb_prox
  - thumb_med
  - index_abd
  - index_prox
  - index_med
  - middle_abd
  - middle_prox
  - middle_med
  - ring_abd
  - ring_prox
  - ring_med
couplings:
  - {follower: thumb_dist, leader: thumb_med, multiplier: 1.0, offset: 0.0}
  - {follower: index_dist, leader: index_med, multiplier: 1.0, offset: 0.0}
  - {follower: middle_dist, leader: middle_med, multiplier: 1.0, offset: 0.0}
  - {follower: ring_dist, leader: ring_med, multiplier: 1.0, offset: 0.0}
# The joints that close a finger (a grasp's closing preload).
flexion_joints:
  - thumb_prox
  - thumb_med
  - index_prox
  - index_med
  - middle_prox
  - middle_med
  - ring_prox
  - ring_med
# The shipped models keep contacts between their own links (Drake filters
# only parent-child pairs).
self_collisions: true
