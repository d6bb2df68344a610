tree: guarded
description: A time-limited search with a fallback, conditions and a status remap.
parameters:
  budget: {type: float, default: 1.0, doc: simulated seconds for the search}
  target: {type: str, default: target-0}
root:
  selector:
    name: find or give up
    memory: true
    children:
      - sequence:
          memory: true
          children:
            - timeout:
                seconds: "{budget}"
                child:
                  wait_sim: {seconds: 0.5}
            - locate_tag: {tag: "{target}", estimate: "{estimate}"}
            - condition: {key: "{estimate}", not_equals: ""}
      - failure_is_success:
          name: give up quietly
          child:
            fail_with: {message: search budget spent}
