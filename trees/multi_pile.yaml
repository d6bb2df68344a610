tree: multi_pile
description: >
  Retrieve a tagged item from one of several piles behind obstacles (the paper's scenario 2): RF says
  which pile, the servo steers the camera around the obstacles to it, and the item is dug out of its
  pile: whatever comes up instead (a cover, a heap item) is set aside until the target does.
scenario: sim/scenarios/multi_pile.yaml
parameters:
  target: {type: str, default: "E200-0000-0001", doc: EPC of the tag to retrieve}
  exploration_budget: {type: float, default: 5.0, doc: "exploration travel (m) for the whole task, as in Sec. VI"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: find the pile, dig the target out
    memory: true
    children:
      - locate_rfid: {tag: "{target}", estimate: "{target_estimate}"}
      - rf_visual_servo: {target: "{target_estimate}", budget: "{exploration_budget}"}
      - subtree: {file: lib/retrieve.yaml, with: {target: "{target}", max_grasp_attempts: "{max_grasp_attempts}", exploration_budget: "{exploration_budget}", grasp_policy: "{grasp_policy}"}}
