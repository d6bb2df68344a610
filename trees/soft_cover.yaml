tree: soft_cover
description: >
  Retrieve a tagged item hidden under a soft cover (the paper's scenario 1): go to the tag, take the
  cover off and set it aside, then retrieve the item from the clutter that was under it.
scenario: sim/scenarios/soft_cover.yaml
parameters:
  target: {type: str, default: "E200-0000-0001", doc: EPC of the tag to retrieve}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: retrieve from under the cover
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
