tree: retrieve
description: >
  Retrieve one located RFID tag: servo until the camera sees the tag's region, grasp, and let the RF
  reader confirm that the target came up. Whatever else came up (a cover, an item of the pile) is set
  aside and the robot looks and tries again, up to max_grasp_attempts times.
parameters:
  target: {type: str, doc: EPC of the tag to retrieve}
  exploration_budget: {type: float, default: 5.0, doc: "exploration travel (m) for the whole task, as in Sec. VI"}
  max_grasp_attempts: {type: int, default: 10, doc: grasp attempts before giving up}
  grasp_policy: {type: str, default: rf, doc: "attempt_grasp's policy: rf (RF-attention DQN) or heuristic"}
  items_set_aside: {type: int, default: 0, doc: "items set aside so far (the caller's count, so that items spread out)"}
outputs:
  grasp_report: {type: any, doc: "the last grasp's report (a carry that loses the item adds its grasp to tried_grasps)"}
  tried_grasps: {type: dict, doc: "grasps per target that lifted nothing (or lost the item), which the next attempt avoids"}
root:
  retry:
    name: until the target is in the gripper
    attempts: "{max_grasp_attempts}"
    child:
      sequence:
        name: locate, servo, grasp, verify
        memory: true
        children:
          - locate_rfid: {tag: "{target}", estimate: "{target_estimate}"}
          - rf_visual_servo: {target: "{target_estimate}", budget: "{exploration_budget}"}
          - attempt_grasp: {target: "{target_estimate}", policy: "{grasp_policy}", report: "{grasp_report}", tried: "{tried_grasps}"}
          - fallback:
              name: target, or set it aside
              memory: true
              children:
                - verify_rfid_moved: {tag: "{target}", report: "{grasp_report}"}
                - success_is_failure:
                    child:
                      set_aside: {away_from: "{target_estimate}", place: nearby, items_set_aside: "{items_set_aside}"}
