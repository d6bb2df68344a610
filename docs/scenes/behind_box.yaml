# Frozen output of rfgrasp_bt.sim.scenarios.generate(occlusions=2, distractors=5, seed=3, target_occlusion='partial').
name: behind_box
description: 'The docs'' exploration example, frozen from the paper grid''s generator (M=2 occluders, N=5 distractors,
  partial occlusion, seed 3): the green target stands behind a 24 cm box, and the arm starts facing away from it,
  so RF-visual servoing explores round the box before the grasp.'
robot:
  start_joints: [-0.9083, -2.6691, 2.4811, -1.6112, -1.2884, -0.8757]
targets: [E200-0000-0001]
objects:
- name: target
  shape: cylinder
  size: [0.056, 0.053]
  position: [0.165, -0.299]
  yaw_deg: -32.82
  color: green
  tag:
    epc: E200-0000-0001
    attributes: {category: target, size: small}
- name: distractor_0
  shape: prism
  size: [0.053, 0.051, 0.032]
  position: [0.026, -0.276]
  yaw_deg: -104.4
  color: blue
- name: distractor_1
  shape: box
  size: [0.05, 0.047, 0.055]
  position: [-0.215, 0.457]
  yaw_deg: -4.5
  color: yellow
- name: distractor_2
  shape: cylinder
  size: [0.036, 0.059]
  position: [0.102, -0.491]
  yaw_deg: 28.3
  color: purple
- name: distractor_3
  shape: cylinder
  size: [0.039, 0.055]
  position: [0.254, 0.308]
  yaw_deg: 121.3
  color: brown
- name: distractor_4
  shape: box
  size: [0.042, 0.05, 0.041]
  position: [-0.246, 0.211]
  yaw_deg: -61.5
  color: blue
occluders:
- name: occluder_0
  kind: box
  size: [0.081, 0.216, 0.236]
  position: [0.199, -0.096]
  yaw_deg: -32.82
- name: occluder_1
  kind: divider
  size: [0.02, 0.183, 0.191]
  position: [0.238, 0.163]
  yaw_deg: 40.94
piles: []
bins: []
