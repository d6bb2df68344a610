# The single_target scene with a faulty RF reader: 20 % of antenna ranges lengthened by multipath (5-30 cm).
# Used by the sensor_faults suite (single-target completion must stay at 95 % or more).
# One green, RFID-tagged target half hidden behind a cardboard box, with a few distractors.
name: single_target_multipath
description: >
  The simplest RF-Grasp task: a tagged green block partly occluded by a large box, three untagged
  distractors nearby. The start pose looks over the table from behind the box.
targets: [E200-0000-0001]
objects:
  - name: target
    shape: box
    size: [0.05, 0.05, 0.05]
    position: [0.20, 0.12]
    color: green
    tag:
      epc: E200-0000-0001
      attributes: {category: toy, size: small}
  - {name: distractor_0, shape: cylinder, size: [0.05, 0.06], position: [0.05, -0.20], color: red}
  - {name: distractor_1, shape: prism, size: [0.06, 0.05, 0.04], position: [0.25, -0.05], yaw_deg: 30, color: yellow}
  - {name: distractor_2, shape: box, size: [0.04, 0.06, 0.04], position: [-0.05, 0.30], yaw_deg: 15, color: blue}
occluders:
  - {name: big_box, kind: box, size: [0.12, 0.22, 0.22], position: [0.08, 0.10]}
bins:
  - {name: bin, size: [0.22, 0.22, 0.10], position: [-0.25, -0.42]}
rf: {outlier_rate: 0.2}
