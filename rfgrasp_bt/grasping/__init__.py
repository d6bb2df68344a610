"""RF-visual grasping (Sec. V): a DQN over height-map crops with RF attention, trained in the pybullet world.

- :mod:`.network`: the two-stream fully convolutional Q network (compact trunk or DenseNet-121), RF kernel
  multiplying the last layer, 16 rotations (:mod:`.rotations`).
- :mod:`.observation`: RF crop + kernel (or the colour baseline's green mask) from perception's height maps.
- :mod:`.policy`: greedy / epsilon-greedy decisions, the heuristic ablation, loading shipped models.
- :mod:`.verification`: did the tag move with the gripper; :mod:`.report`: what one attempt hands on;
  :mod:`.clearance`: whether the palm clears the map; :mod:`.top_surface`: a grasp on the highest surface.
  The ticked grasp primitive is the motion layer's (:mod:`rfgrasp_bt.motion.grasp`).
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
        "rewards": ["grasp_reward"],
        "verification": ["fuse_with_scatter", "moved_with_tool"],
    },
)

__all__ = [
    "POLICIES",
    "AttentionCrop",
    "CheckpointError",
    "GraspDecision",
    "GraspPolicy",
    "GraspQNetwork",
    "NetworkConfig",
    "color_attention",
    "fuse_with_scatter",
    "grasp_reward",
    "load_checkpoint",
    "load_network",
    "load_policy",
    "moved_with_tool",
    "rf_attention",
    "save_checkpoint",
    "shipped_model_path",
]
