tree: prioritized_sorting
description: >
  Sort every tagged item of a class into a bin (the paper's scenario 3): the RF inventory says which
  items match, each is retrieved and dropped in the bin (an item that cannot be retrieved does not
  stop the others), and the task is complete only when every one of them reads inside the bin.
scenario: sim/scenarios/prioritized_sorting.yaml
parameters:
  query: {type: dict, default: {category: fragile}, doc: tag attributes that select the items to sort}
  bin: {type: str, default: bin, doc: the place the items go}
  exploration_budget: {type: float, default: 15.0, doc: "exploration travel (m) for all items together"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts per item before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: sort the class into the bin
    memory: true
    children:
      - select_targets: {query: "{query}", targets: "{targets}"}
      - for_each:
          items: "{targets}"
          as: target
          child:
            failure_is_success:
              name: on to the next item (the final check tells)
              child:
                retry:
                  name: until this item reads in the bin
                  attempts: 3
                  child:
                    fallback:
                      name: in the bin already, or retrieve and bin it
                      memory: true
                      children:
                        - tag_in_place: {tag: "{target}", place: "{bin}"}
                        - sequence:
                            name: retrieve and bin one item
                            memory: true
                            children:
                              - subtree:
                                  file: lib/retrieve.yaml
                                  with:
                                    target: "{target}"
                                    max_grasp_attempts: "{max_grasp_attempts}"
                                    exploration_budget: "{exploration_budget}"
                                    grasp_policy: "{grasp_policy}"
                                    grasp_report: "{grasp_report}"
                                    tried_grasps: "{tried_grasps}"
                              - place_in_bin: {tag: "{target}", place: "{bin}", report: "{grasp_report}", tried: "{tried_grasps}"}
      - tags_in_place: {tags: "{targets}", place: "{bin}"}
