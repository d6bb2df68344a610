tree: bad
parameters:
  target: {type: str, default: target-0}
  attempts: {type: integr, default: 3}
root:
  sequence:
    memory: true
    children:
      - locate_tg: {tag: "{target}"}
      - locate_tag: {tga: "{target}", estimate: "{estimate}"}
      - record: {value: "{estimat}"}
      - retry:
          attempts: 0
          child:
            sequence:
              children:
                - succeed_after: {ticks: two}
