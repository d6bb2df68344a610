tree: soft_cover
description: >
  Retrieve a tagged item hidden under a soft cover (the paper's scenario 1): go to the tag, take the
  cover off and set it aside, then retrieve the item from the clutter that was under it. A cover grasp
  that missed (or a retrieval that gave up) leads to another try, up to max_cover_attempts. Where the RF reads of
  the lift said the target came up with the cover and the reads after say it did not, what the jaws hold is
  the cover after all: it is set aside before the next try, not dropped back on the target. A cover
  leaning steep on a box shows nothing the jaws can pinch: the closed jaws drag it off the box, and
  the next try pinches it where it fell. When no cover grasp works, the grasping network takes what
  lies there, setting aside whatever is not the target, as in the paper. The first
  search may end without eq. (2): what the cover hides stays hidden from every view until the cover is
  off, so that search has a budget of its own (cover_search_budget) and the cover comes off either way.
scenario: sim/scenarios/soft_cover.yaml
parameters:
  target: {type: str, default: "E200-0000-0001", doc: EPC of the tag to retrieve}
  exploration_budget: {type: float, default: 5.0, doc: "exploration travel (m) for the whole task, as in Sec. VI"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  max_cover_attempts: {type: int, default: 3, doc: "tries at taking the cover off (a grasp that missed it, or lifted the wrong thing)"}
  cover_search_budget: {type: float, default: 2.5, doc: "run travel (m) after which the search before the cover grasp gives up and the cover is taken off anyway"}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: retrieve from under the cover
    memory: true
    children:
      - locate_rfid: {tag: "{target}", estimate: "{target_estimate}"}
      - failure_is_success:
          name: search, as far as the cover lets it
          child:
            rf_visual_servo: {target: "{target_estimate}", budget: "{cover_search_budget}"}
      - fallback:
          name: with the cover off, or without
          memory: true
          children:
            - retry:
                name: until the target is out
                attempts: "{max_cover_attempts}"
                child:
                  fallback:
                    name: uncover and retrieve
                    memory: true
                    children:
                      - sequence:
                          memory: true
                          children:
                            - remove_cover: {target: "{target_estimate}", items_set_aside: "{items_set_aside}", lifted_target: "{cover_lifted_target}"}
                            - subtree: {file: lib/retrieve.yaml, with: {target: "{target}", max_grasp_attempts: "{max_grasp_attempts}", exploration_budget: "{exploration_budget}", grasp_policy: "{grasp_policy}", items_set_aside: "{items_set_aside}"}}
                      - sequence:
                          name: the target came up with the cover
                          memory: true
                          children:
                            - condition: {key: "{cover_lifted_target}", equals: true}
                            - fallback:
                                name: the target, or the cover after all
                                memory: true
                                children:
                                  - tag_in_gripper: {tag: "{target}", before: "{target_estimate}"}
                                  - success_is_failure:
                                      name: set the cover aside, then try again
                                      child:
                                        set_aside: {away_from: "{target_estimate}", items_set_aside: "{items_set_aside}"}
                      - success_is_failure:
                          name: then pinch it again
                          child:
                            sequence:
                              name: pull the cover off what it leans on
                              memory: true
                              children:
                                - condition: {key: "{cover_nothing_to_pinch}", equals: true}
                                - drag_cover: {target: "{target_estimate}"}
            - subtree:
                name: retrieve as the grasping network sees it
                file: lib/retrieve.yaml
                with: {target: "{target}", max_grasp_attempts: "{max_grasp_attempts}", exploration_budget: "{exploration_budget}", grasp_policy: "{grasp_policy}", items_set_aside: "{items_set_aside}"}
