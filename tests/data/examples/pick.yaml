tree: pick
description: Locate one tag and pick it, with retries; report the estimate it picked at.
parameters:
  target: {type: str, doc: EPC of the tag to pick}
  attempts: {type: int, default: 2, doc: grasp tries in total}
outputs:
  picked: {type: str, doc: the estimate the item was picked at}
root:
  sequence:
    name: pick one
    memory: true
    children:
      - locate_tag: {tag: "{target}", estimate: "{estimate}"}
      - retry:
          attempts: "{attempts}"
          child:
            flaky: {failures: 1}
      - record: {value: "{estimate}", label: picked}
      - locate_tag: {tag: "{target}", estimate: "{picked}"}
