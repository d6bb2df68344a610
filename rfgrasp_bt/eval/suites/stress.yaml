suite: stress
description: >-
  How the team finds crashes before users do: the four task trees on scenes drawn from a much wider
  distribution than the paper's grid (rfgrasp_bt.sim.scenarios.stress): 0-6 occluders of varied size,
  yaw and kind, dividers, piles on and around the target, soft covers, open boxes of heaps, bins,
  start poses across the reachable space, and per-scene RF errors (0.5-3 cm range noise, up to 30 %
  missed reads, 15 % missed antennas and 20 % multipath outliers). 50 seeds x 4 kinds = 200 trials.
seeds: 50
limits: {max_grasp_attempts: 10, exploration_budget: 5.0}
run_limits: {max_sim_time: 1200}
systems:
  rfgrasp:
    label: RF-Grasp
    tree: trees/single_target.yaml
scenarios:
  - {name: single_target, generate: {stress: single_target}}
  - name: soft_cover
    generate: {stress: soft_cover}
    tree: trees/soft_cover.yaml
  - name: multi_pile
    generate: {stress: multi_pile}
    tree: trees/multi_pile.yaml
  - name: prioritized_sorting
    generate: {stress: prioritized_sorting}
    tree: trees/prioritized_sorting.yaml
    success: targets_in_place
    # Up to four items, each with the single-target budget of Sec. VI.
    limits: {max_grasp_attempts: 40, exploration_budget: 20.0}
