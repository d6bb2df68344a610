tree: baseline_single_target
description: >
  The paper's vision-only baseline on the single-target task: explore without RF (uniform belief
  weights, stop once more than 100 green pixels are seen), then grasp with colour attention on the
  green target. With RF off nothing can confirm which item came up: the first lift ends the task,
  and the evaluation judges it from the world.
scenario: sim/scenarios/single_target.yaml
parameters:
  exploration_budget: {type: float, default: 5.0, doc: "exploration travel (m) for the whole task, as in Sec. VI"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: color, doc: "attempt_grasp's policy: color (green-mask DQN)"}
root:
  retry:
    name: search by colour, grasp the green item
    attempts: "{max_grasp_attempts}"
    child:
      sequence:
        memory: true
        children:
          - rf_visual_servo: {rf_bias: false, budget: "{exploration_budget}"}
          - attempt_grasp: {policy: "{grasp_policy}"}
