suite: sensor_faults
description: >-
  The single-target task with a faulty RF reader (20 % multipath outliers; 3 cm range noise): RF-Grasp must still complete 95 % of the trials.
seeds: 20
limits: {max_grasp_attempts: 10, exploration_budget: 5.0}
run_limits: {max_sim_time: 1200}
systems:
  rfgrasp:
    label: RF-Grasp
    tree: trees/single_target.yaml
scenarios:
  - {name: multipath_20pct, file: sim/scenarios/single_target_multipath.yaml}
  - {name: range_noise_3cm, file: sim/scenarios/single_target_range_noise.yaml}
