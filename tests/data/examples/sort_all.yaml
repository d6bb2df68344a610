tree: sort_all
description: Pick every target the inventory lists, one subtree instance per item.
parameters:
  count: {type: int, default: 2, doc: how many targets to list}
root:
  sequence:
    memory: true
    children:
      - list_targets: {count: "{count}", targets: "{targets}"}
      - for_each:
          items: "{targets}"
          as: target
          child:
            subtree:
              file: pick.yaml
              with: {target: "{target}", picked: "{last_picked}", attempts: 3}
      - record: {value: "{last_picked}", label: last}
