tree: control
description: The BT.CPP control nodes (fake skills) - blackboard writes, switch, if/else, thresholds, time.
parameters:
  mode: {type: str, default: sorting, doc: sorting or single}
  limit: {type: int, default: 3}
outputs:
  plan: {type: str, doc: what the tree chose to do}
root:
  sequence:
    memory: true
    children:
      - set_blackboard: {key: "{wanted}", value: "{limit}"}
      - switch:
          key: "{mode}"
          cases: [sorting, single]
          children:
            - set_blackboard: {key: "{plan}", value: sort every item}
            - set_blackboard: {key: "{plan}", value: pick one target}
            - always_failure: {name: unknown mode}
      - if_then_else:
          children:
            - condition: {key: "{wanted}", equals: "{limit}"}
            - delay: {seconds: 0.2, child: {record: {value: "{plan}", label: plan}}}
            - always_failure: {}
      - while_do_else:
          children:
            - condition: {key: "{mode}", equals: sorting}
            - succeed_after: {ticks: 2}
            - fail_with: {message: not sorting any more}
      - parallel:
          success_threshold: 2
          failure_threshold: 2
          children:
            - succeed_after: {ticks: 1}
            - succeed_after: {ticks: 3}
            - fail_with: {message: one of three may fail}
      - wall_timeout:
          seconds: 60
          child:
            sleep: {seconds: 0.3}
      - always_success: {name: done}
