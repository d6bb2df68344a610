tree: multi_pile
description: >
  Retrieve a tagged item from one of several piles behind obstacles (the paper's scenario 2): RF says
  which pile, the servo steers the camera around the obstacles to it, the cover comes off, and the
  item is dug out of its pile.
scenario: sim/scenarios/multi_pile.yaml
parameters:
  target: {type: str, default: "target-0", doc: EPC of the tag to retrieve}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: find the pile, uncover, retrieve
    memory: true
    children:
      - locate_rfid: {tag: "{target}", estimate: "{target_estimate}"}
      - rf_visual_servo: {target: "{target_estimate}"}
      - fallback:
          name: uncover and retrieve
          memory: true
          children:
            - sequence:
                memory: true
                children:
                  - remove_cover: {target: "{target_estimate}"}
                  - subtree: {file: lib/retrieve.yaml, with: {target: "{target}", max_grasp_attempts: "{max_grasp_attempts}", grasp_policy: "{grasp_policy}"}}
            - tag_in_gripper: {tag: "{target}"}   # what came up with the cover was the target itself
