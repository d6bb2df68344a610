suite: paper_fixed_start
description: >-
  The easier, older layout of the paper's grid: every trial starts from the same pose, and the partly
  occluded target usually sticks out where the start camera sees it, so most trials need little or no
  exploration. Kept for comparison with earlier results; the `paper` suite is the paper's experiment.
seeds: 10
limits: {max_grasp_attempts: 10, exploration_budget: 5.0}
# A guard against a stuck run, in simulated time so that it cannot make results depend on machine load.
run_limits: {max_sim_time: 1200}
systems:
  baseline:
    label: Baseline
    tree: trees/baseline_single_target.yaml
  rfgrasp:
    label: RF-Grasp
    tree: trees/single_target.yaml
scenarios:
  - {name: M0N5, generate: {occlusions: 0, distractors: 5, target_occlusion: partial, start: fixed}}
  - {name: M1N1, generate: {occlusions: 1, distractors: 1, target_occlusion: partial, start: fixed}}
  - {name: M2N5, generate: {occlusions: 2, distractors: 5, target_occlusion: partial, start: fixed}}
  - {name: M3N10, generate: {occlusions: 3, distractors: 10, target_occlusion: partial, start: fixed}}
  - {name: M4N13, generate: {occlusions: 4, distractors: 13, target_occlusion: partial, start: fixed}}
  - {name: M5N15, generate: {occlusions: 5, distractors: 15, target_occlusion: partial, start: fixed}}
