tree: single_target
description: Retrieve one RFID-tagged object, wherever it is hidden.
scenario: sim/scenarios/single_target.yaml
parameters:
  target: {type: str, default: "E200-0000-0001", doc: EPC of the tag to retrieve}
  exploration_budget: {type: float, default: 5.0, doc: "exploration travel (m) for the whole task, as in Sec. VI"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
root:
  sequence:
    name: retrieve target
    memory: true
    children:
      - retry:
          attempts: "{max_grasp_attempts}"
          child:
            sequence:
              memory: true
              children:
                - locate_rfid: {tag: "{target}", estimate: "{target_estimate}"}   # fresh reads each attempt
                - rf_visual_servo: {target: "{target_estimate}", budget: "{exploration_budget}"}
                - attempt_grasp: {target: "{target_estimate}", policy: "{grasp_policy}", report: "{grasp_report}"}
                - fallback:
                    name: target, or set it aside
                    memory: true
                    children:
                      - verify_rfid_moved: {tag: "{target}", report: "{grasp_report}"}
                      - success_is_failure:
                          child:
                            set_aside: {away_from: "{target_estimate}", place: nearby}
