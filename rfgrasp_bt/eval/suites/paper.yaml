suite: paper
description: >-
  Table I and the travelled-distance figure of the paper (Sec. VII-A): RF-Grasp against the baseline
  (GBSP exploration without RF, DQN with colour attention on a green target) over 0-5 occlusions,
  10 seeds each; both systems see the same worlds and initial poses. As in Sec. VI, each trial starts
  from its own random pose that sees one or more occluded regions but not the target (fewer than 100
  green pixels, checked by rendering); the target is partially occluded, so that some reachable view
  shows the baseline more than 100 green pixels.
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
  - {name: M0N5, generate: {occlusions: 0, distractors: 5}}
  - {name: M1N1, generate: {occlusions: 1, distractors: 1}}
  - {name: M2N5, generate: {occlusions: 2, distractors: 5}}
  - {name: M3N10, generate: {occlusions: 3, distractors: 10}}
  - {name: M4N13, generate: {occlusions: 4, distractors: 13}}
  - {name: M5N15, generate: {occlusions: 5, distractors: 15}}
