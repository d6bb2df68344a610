"""RF-visual grasping (Sec. V): a DQN over height-map crops with RF attention, trained in the pybullet world.

- :mod:`.network`: the two-stream fully convolutional Q network (compact trunk or DenseNet-121), RF kernel
  multiplying the last layer, 16 rotations (:mod:`.rotations`).
- :mod:`.observation`: RF crop + kernel (or the colour baseline's green mask) from perception's height maps.
- :mod:`.policy`: greedy / epsilon-greedy decisions, the heuristic ablation, loading shipped models.
- :mod:`.primitive`: the ticked top-down grasp; :mod:`.verification`: did the tag move with the gripper.
- :mod:`.rewards`, :mod:`.replay`, :mod:`.trainer`, :mod:`.training`, :mod:`.environment`, :mod:`.scenes`:
  training (``rfgrasp train-grasp``, :mod:`.cli`); :mod:`.checkpoint`: weights-only checkpoints;
  :mod:`.evaluation`: held-out grasp success.
"""

from rfgrasp_bt.lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "checkpoint": ["CheckpointError", "load_checkpoint", "load_network", "save_checkpoint"],
        "network": ["GraspQNetwork", "NetworkConfig"],
        "observation": ["AttentionCrop", "color_attention", "rf_attention"],
        "policy": ["POLICIES", "GraspDecision", "GraspPolicy", "load_policy", "shipped_model_path"],
        "primitive": ["GraspOutcome", "GraspPrimitive"],
        "rewards": ["grasp_reward"],
        "verification": ["fuse_estimates", "moved_with_tool"],
    },
)

__all__ = [
    "POLICIES",
    "AttentionCrop",
    "CheckpointError",
    "GraspDecision",
    "GraspOutcome",
    "GraspPolicy",
    "GraspPrimitive",
    "GraspQNetwork",
    "NetworkConfig",
    "color_attention",
    "fuse_estimates",
    "grasp_reward",
    "load_checkpoint",
    "load_network",
    "load_policy",
    "moved_with_tool",
    "rf_attention",
    "save_checkpoint",
    "shipped_model_path",
]
