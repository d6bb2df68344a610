tree: retrieve
description: Locate a tag, then try to pick it with retries (fake skills).
parameters:
  target: {type: str, default: "target-0", doc: EPC of the tag to retrieve}
  max_attempts: {type: int, default: 3}
root:
  sequence:
    name: retrieve target
    memory: true
    children:
      - locate_tag: {tag: "{target}", estimate: "{target_estimate}"}
      - retry:
          attempts: "{max_attempts}"
          child:
            sequence:
              name: attempt
              memory: true
              children:
                - succeed_after: {ticks: 2}
                - flaky: {failures: 2}
                - record: {value: "{target_estimate}", label: picked}
