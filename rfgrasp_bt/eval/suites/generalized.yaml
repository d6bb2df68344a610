suite: generalized
description: >-
  The generalized mechanical-search tasks of Sec. VII-B, which the colour baseline cannot do: a target
  under a soft cover, multiple piles behind obstacles, and sorting every tagged item of a class into a bin.
seeds: 10
limits: {max_grasp_attempts: 10, exploration_budget: 5.0}
# A guard against a stuck run, in simulated time so that it cannot make results depend on machine load.
run_limits: {max_sim_time: 1800}
systems:
  rfgrasp:
    label: RF-Grasp
scenarios:
  - name: soft_cover
    file: sim/scenarios/soft_cover.yaml
    tree: trees/soft_cover.yaml
  - name: multi_pile
    file: sim/scenarios/multi_pile.yaml
    tree: trees/multi_pile.yaml
  - name: prioritized_sorting
    file: sim/scenarios/prioritized_sorting.yaml
    tree: trees/prioritized_sorting.yaml
    success: targets_in_place
    # Three targets, each with the single-target budget of Sec. VI.
    limits: {max_grasp_attempts: 30, exploration_budget: 15.0}
