# The target lies under a soft cover (a chain of hinged plates, like packing paper): the camera cannot
# see it at all, RF can. The gripper can pinch a fold of the cover and drop it in the set-aside area.
name: soft_cover
description: >
  A green tagged block and a distractor under a six-plate soft cover; two loose distractors and a
  box occluder elsewhere. Set-aside area near the robot's left.
targets: [E200-0000-0001]
objects:
  - name: target
    shape: cylinder
    size: [0.05, 0.05]
    position: [0.22, -0.08]
    color: green
    tag:
      epc: E200-0000-0001
      attributes: {category: toy, size: small}
  - {name: hidden_distractor, shape: box, size: [0.045, 0.045, 0.04], position: [0.16, -0.02], color: red}
  - {name: distractor_0, shape: prism, size: [0.06, 0.05, 0.04], position: [0.05, 0.25], yaw_deg: 40, color: orange}
  - {name: distractor_1, shape: box, size: [0.05, 0.04, 0.05], position: [0.30, 0.20], color: purple}
occluders:
  - {name: box, kind: box, size: [0.10, 0.18, 0.20], position: [0.02, -0.30], yaw_deg: 10}
covers:
  - {name: cover, size: [0.30, 0.36], position: [0.19, -0.06], segments: 6}
set_aside:
  position: [-0.28, 0.42]
  size: [0.22, 0.26]
