# Several tagged items; three are "fragile" (the class to sort first) and go into the bin. Others are
# tagged with another category, some untagged; one fragile item is hidden behind a box.
name: prioritized_sorting
description: >
  Sort the fragile items (by their RFID attribute 'category') into the bin before anything else.
  Three fragile items (one green), three tagged 'clothing' items and two untagged distractors.
targets: [E200-0000-0101, E200-0000-0102, E200-0000-0103]
objects:
  - name: fragile_1
    shape: box
    size: [0.05, 0.05, 0.05]
    position: [0.22, 0.16]
    color: green
    tag: {epc: E200-0000-0101, attributes: {category: fragile, size: small, priority: 1}}
  - name: fragile_2
    shape: cylinder
    size: [0.05, 0.06]
    position: [0.28, -0.18]
    color: white
    tag: {epc: E200-0000-0102, attributes: {category: fragile, size: small, priority: 1}}
  - name: fragile_3
    shape: prism
    size: [0.06, 0.05, 0.04]
    position: [0.02, 0.28]
    color: pink
    tag: {epc: E200-0000-0103, attributes: {category: fragile, size: small, priority: 1}}
  - name: clothing_1
    shape: box
    size: [0.06, 0.05, 0.04]
    position: [0.10, -0.05]
    color: blue
    tag: {epc: E200-0000-0201, attributes: {category: clothing, size: medium, priority: 2}}
  - name: clothing_2
    shape: box
    size: [0.05, 0.06, 0.045]
    position: [0.30, 0.02]
    color: purple
    tag: {epc: E200-0000-0202, attributes: {category: clothing, size: medium, priority: 2}}
  - name: clothing_3
    shape: cylinder
    size: [0.055, 0.05]
    position: [0.12, 0.36]
    color: orange
    tag: {epc: E200-0000-0203, attributes: {category: clothing, size: medium, priority: 2}}
  - {name: untagged_0, shape: box, size: [0.04, 0.04, 0.04], position: [0.25, 0.32], color: red}
  - {name: untagged_1, shape: prism, size: [0.06, 0.05, 0.035], position: [0.0, -0.30], yaw_deg: 60, color: yellow}
occluders:
  - {name: box, kind: box, size: [0.10, 0.20, 0.22], position: [0.13, 0.16], yaw_deg: 0}
bins:
  - {name: bin, size: [0.24, 0.24, 0.10], position: [-0.22, -0.40], color: blue}
