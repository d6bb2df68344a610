# Two open boxes of five items each; the green tagged target is buried in one of them. A divider and
# a tall box stand in the way of the camera's first view.
name: multi_pile
description: >
  Two open boxes, each holding a heap of five items (the target is one of the five in box_a), plus
  two obstacles. RF tells which box to search; the camera cannot see into the heap.
targets: [E200-0000-0001]
objects:
  - name: target
    shape: box
    size: [0.045, 0.045, 0.045]
    position: [0.20, 0.20]
    color: green
    tag:
      epc: E200-0000-0001
      attributes: {category: toy, size: small}
piles:
  - {name: heap_a, around: target, count: 4, radius: 0.055, size_range: [0.04, 0.06]}
  - {name: heap_b, center: [0.20, -0.22], count: 5, radius: 0.05, size_range: [0.035, 0.055]}
bins:
  - {name: box_a, size: [0.22, 0.22, 0.10], position: [0.20, 0.20], color: cardboard}
  - {name: box_b, size: [0.22, 0.22, 0.10], position: [0.20, -0.22], color: cardboard}
occluders:
  - {name: divider, kind: divider, size: [0.02, 0.30, 0.24], position: [0.05, 0.0], yaw_deg: 0}
  - {name: tall_box, kind: box, size: [0.10, 0.14, 0.22], position: [-0.02, 0.30]}
