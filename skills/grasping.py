"""Grasping skills: ``attempt_grasp`` (RF-visual DQN grasp) and ``verify_rfid_moved`` (RF check of the lift).

``attempt_grasp`` refreshes the shared workspace map with a wrist-camera frame, builds the height
maps, crops them around the attention centre (the tag estimate, or the green blob for the colour
baseline), lets the policy choose a pixel, height and rotation, and runs the top-down grasp
primitive (:mod:`rfgrasp_bt.motion`) tick by tick. It writes a :class:`GraspReport` (what was attempted,
the tool's lift, and RF reads of the target taken while the jaws closed) to its ``report`` port;
``verify_rfid_moved`` reads it from its own ``report`` port (both ``{grasp_report}`` unless a tree
wires them otherwise), reads the tag again and tests whether it moved with the tool.

The network decides on an 11 cm crop; what it cannot see there is checked before a grasp is taken
(:meth:`GraspPolicy.decide`'s ``feasible``, :func:`rfgrasp_bt.grasping.clearance.feasibility`): the palm
and the open fingers must clear the fused map (they reach past the crop, into a tall box or onto a
divider beside the target) and the arm must reach the grasp (IK at either half turn) with its links off
the map, in the other wrist configuration where the nearest one hangs the wrist over a box's edge
(:mod:`rfgrasp_bt.motion.wrist`; the grasp primitive then turns into it above the grasp); the best grasp
that passes is taken. The check reads the cautious map (what no frame saw may stand there: a box never in
view is no table); where nothing passes it, the arm looks straight down over the target (the gap beside a
tall box, or the box's top, may have been seen only from the side, or not at all) and decides again on the
new frame, then, where nothing passes still, on what the camera saw; where no grasp passes that either, the
skill fails without grasping: an arm that drives the network's best pixel into a box beside the target only
collides. The wrist, above the grasp, must clear the voxels and the wall map (a box seen from the side stands as
high as the free space seen above it); where every grasp the network values puts it over a box's edge, the arm looks
down the same way first, since that box's top may be out of every frame so far.

A retry in an unchanged scene would repeat the same argmax, so every grasp that lifts nothing is
remembered in the ``tried`` port (grasps per target EPC; the colour baseline's under ``color``), read
back by the next attempt and suppressed in its decision (see ``suppress_tried``). The jaw's half turn
is chosen to keep the wrist camera clear of the fused map (see ``clearer_half_turn``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Future
from functools import partial
from typing import TYPE_CHECKING, TypeAlias

import numpy as np

from rfgrasp_bt.config import GraspingConfig
from rfgrasp_bt.errors import InputError
from rfgrasp_bt.grasping.clearance import (
    arm_reaches,
    arm_transit_height,
    clear_half_turns,
    feasibility,
    pushed_grasp_clear,
    transit_height,
)
from rfgrasp_bt.grasping.report import GraspReport
from rfgrasp_bt.interfaces import TagEstimate
from rfgrasp_bt.motion import (
    GRIPPER_OPEN,
    GraspPrimitive,
    MotionScript,
    Step,
    ToolMove,
    joint_move_clear,
    look_down_steps,
    top_down_pose,
    way_clear,
)
from rfgrasp_bt.motion.wrist import wrist_turn
from rfgrasp_bt.registry import register_skill
from rfgrasp_bt.skill import InputPort, OutputPort, Skill, Status

if TYPE_CHECKING:  # torch, scipy and rerun are imported when a grasp is attempted, not when registered
    from rfgrasp_bt.grasping.observation import AttentionCrop
    from rfgrasp_bt.grasping.policy import GraspDecision, GraspPolicy, TriedGrasp
    from rfgrasp_bt.perception.heightmap import HeightMaps
    from rfgrasp_bt.perception.workspace_map import WorkspaceMap

    #: What the worker hands back: the policy, the attention crop and its Q maps.
    _Evaluation: TypeAlias = tuple[GraspPolicy, AttentionCrop, np.ndarray]

__all__ = [
    "AttemptGrasp",
    "VerifyRFIDMoved",
    "GRASP_REPORT",
    "GRASP_FAILURES_METRIC",
    "WRIST_CLEAR_Q_FRACTION",
    "remember_tried",
    "tried_key",
]

#: The blackboard entry ``attempt_grasp`` writes its report to and ``verify_rfid_moved`` reads, unless wired.
GRASP_REPORT = "grasp_report"
#: Metrics ``GRASP_FAILURES_METRIC/<why>`` count the grasps that held nothing by
#: :attr:`~rfgrasp_bt.motion.grasp.GraspOutcome.failure`; ``.../refused`` the decisions where no grasp cleared the map.
GRASP_FAILURES_METRIC = "grasp_failures"


def tried_key(epc: str | None) -> str:
    """The entry of the ``tried`` port's mapping that holds one target's failed grasps."""
    return epc or "color"


def remember_tried(skill: Skill, epc: str | None, grasp: TriedGrasp) -> None:
    """Append ``grasp`` to this target's entry of ``skill``'s ``tried`` port (read back, written whole)."""
    tried = dict(skill.get("tried")) if skill.has("tried") else {}
    tried[tried_key(epc)] = [*tried.get(tried_key(epc), []), grasp]
    skill.set("tried", tried)


#: A grasp whose wrist clears the map is taken over the network's best (whose wrist would graze a box's edge)
#: when its Q value is at least this fraction of the best's.
WRIST_CLEAR_Q_FRACTION = 0.8


@register_skill
class AttemptGrasp(Skill):
    """Grasp with the RF-attention DQN (or the colour baseline, or a heuristic): RUNNING while moving,
    SUCCESS when something was lifted (the jaws stayed apart), FAILURE otherwise."""

    NAME = "attempt_grasp"
    PORTS = {
        "target": InputPort(TagEstimate, None, doc="tag estimate to attend to, e.g. {target_estimate} (rf, heuristic)"),
        "policy": InputPort(str, "rf", doc="rf (RF attention DQN) | color (green-mask baseline DQN) | heuristic"),
        "model": InputPort(str, "", doc="checkpoint path; empty = the model shipped for the policy"),
        "reads": InputPort(int, 4, doc="RF reads of the target taken while the jaws close (for verify_rfid_moved)"),
        "max_rise": InputPort(
            float,
            0.15,
            doc="highest (m) a grasp may close above the target's estimate: on the tagged item or on what lies on "
            "it, not on the top of a tall box beside it or of a cover taut over one; 0: no limit",
        ),
        "look_height": InputPort(
            float,
            0.42,
            doc="tool height (m) of the look down over the target taken when no grasp clears the map as seen "
            "so far (what no frame saw counts as in the way); 0: no look down",
        ),
        "report": OutputPort(
            GraspReport, doc="the attempt, its lift and RF reads (for verify_rfid_moved)", key=GRASP_REPORT
        ),
        "tried": OutputPort(
            dict,
            doc="grasps that lifted nothing, per target EPC ('color': colour baseline); a retry aims elsewhere",
            key="tried_grasps",
        ),
    }
    PRELOAD = (
        "rfgrasp_bt.grasping.observation",
        "rfgrasp_bt.grasping.policy",
        "rfgrasp_bt.grasping.rerun_log",
        "rfgrasp_bt.perception.workspace_map",
    )

    def initialise(self) -> None:
        self._primitive: GraspPrimitive | None = None
        self._decision: GraspDecision | None = None
        self._reads: list[TagEstimate] = []
        self._epc: str | None = None
        self._target: TagEstimate | None = None
        self._job: Future[_Evaluation | str] | None = None
        self._map: WorkspaceMap | None = None
        self._heightmaps: HeightMaps | None = None
        self._look: MotionScript | None = None
        self._look_reason = ""
        self._looked = False
        self._wrist_over_edge = False
        self._decided_on: HeightMaps | None = None  # the maps _decide checked the grasp on

    def _policy(self, kind: str, model: str) -> GraspPolicy:
        from rfgrasp_bt.grasping.policy import load_policy

        return self.ctx.resource(f"grasp/policy/{kind}/{model}", lambda: load_policy(kind, model or None))

    def _start(self) -> Status:
        """Fuse a fresh frame, then attend and evaluate the network (in the real-time runtime's worker)."""
        from rfgrasp_bt.grasping.policy import POLICIES
        from rfgrasp_bt.perception.workspace_map import WorkspaceMap

        kind = str(self.get("policy"))
        if kind not in POLICIES:
            self.feedback_message = f"unknown policy {kind!r}; choose one of {', '.join(POLICIES)}"
            return Status.FAILURE
        target = self.get("target") if self.has("target") else None
        if kind != "color" and target is None:
            self.feedback_message = f"policy {kind!r} needs a target tag estimate"
            return Status.FAILURE
        self._map = self.ctx.resource("workspace_map", WorkspaceMap)
        self._map.integrate(self.ctx.capture())
        self._heightmaps = self._map.heightmaps()
        self._epc = target.epc if target is not None else None
        self._target = target
        self._job = self.ctx.compute(self._evaluate, kind, str(self.get("model")), self._heightmaps, target)
        return self._await_evaluation()

    def _evaluate(self, kind: str, model: str, heightmaps: HeightMaps, target: TagEstimate | None) -> _Evaluation | str:
        """The attention crop and the network's Q maps over it, or why there are none (no world access)."""
        from rfgrasp_bt.grasping.observation import color_attention, rf_attention

        config = GraspingConfig()
        attention: AttentionCrop | None
        if kind == "color":
            attention = color_attention(heightmaps, config)
            if attention is None:
                return "colour attention: no green blob in the height map"
        else:
            assert target is not None  # checked in _start: only the colour baseline goes without one
            attention = rf_attention(heightmaps, target, config)
        try:
            policy = self._policy(kind, model)
        except (InputError, ValueError) as exc:
            return f"cannot load the {kind} grasp model: {exc}"
        return policy, attention, policy.q_maps(attention)

    def _await_evaluation(self) -> Status:
        """RUNNING until the Q maps are in; then the best feasible grasp (IK runs here) and its primitive."""
        from rfgrasp_bt.grasping.rerun_log import log_decision

        assert self._job is not None and self._map is not None and self._heightmaps is not None
        if not self._job.done():
            self.feedback_message = "deciding the grasp (in the worker)"
            return Status.RUNNING
        job, self._job = self._job, None
        evaluation = job.result()
        if isinstance(evaluation, str):
            self.feedback_message = evaluation
            return Status.FAILURE
        policy, attention, q_maps = evaluation
        heightmaps = self._heightmaps
        cautious = self._map.cautious_heightmaps()
        self._decision = self._decide(policy, attention, q_maps, cautious)
        # A wrist over a box's edge may be over a top that no frame saw (the cautious map raises it): look first.
        in_doubt = not self._decision.feasible or self._wrist_over_edge
        if in_doubt and not self._looked and float(self.get("look_height")) > 0:
            look = self._look_down_steps()
            if look is not None:
                return self._look_down(
                    look,
                    "the best grasp's wrist would pass over a box's edge"
                    if self._decision.feasible
                    else "no grasp clears the map as seen so far",
                )
            self._looked = True
            self.ctx.metrics.add("grasp_look_downs_blocked")
        if not self._decision.feasible:
            # What the cautious map still raises after the look down lies in the shadows of what the camera saw
            # from above: now the grasps that clear what it saw (stress soft_cover seed 127: a cover sloping up
            # a tall box, where 1 of 968 sampled grasps cleared the cautious map and 22 the plain one).
            self._decision = self._decide(policy, attention, q_maps, heightmaps)
        log_decision(self.ctx.logger, heightmaps, attention, self._decision)
        if not self._decision.feasible:
            self.ctx.metrics.add(f"{GRASP_FAILURES_METRIC}/refused")
            self.feedback_message = (
                "no grasp among the network's best clears the map: the palm, the open fingers or the wrist "
                "camera would come down on something beside the target, or where no frame has seen"
            )
            if (rise := self._max_rise()) is not None:
                self.feedback_message += f", or it closes over {rise:g} m above the target"
            return Status.FAILURE
        if self._wrist_over_edge:
            self.ctx.metrics.add("grasp_wrist_over_edge")
        robot, decision = self.ctx.robot, self._decision
        transit = transit_height(cautious, robot.tool_pose()[:2, 3], decision.position)
        assert self._decided_on is not None
        reaches = arm_reaches(robot, self._map.obstacle_distance, other_wrist=True)
        turns = clear_half_turns(self._decided_on, reaches, decision) or (0.0, math.pi)
        self._primitive = GraspPrimitive(
            robot,
            decision.position,
            decision.yaw,
            self.ctx.world.control_period,
            clearance=self._map.obstacle_distance,
            transit_height=arm_transit_height(
                robot, self._map.obstacle_distance, decision.position, decision.yaw, transit
            ),
            wrist_turn=partial(wrist_turn, robot, self._map.obstacle_distance),
            half_turns=turns,
            pushed_clear=pushed_grasp_clear(self._decided_on, seen=heightmaps),
        )
        turned = ""
        if self._primitive.turn is not None:
            self.ctx.metrics.add("grasp_wrist_turns")
            turned = f", the wrist turned over {self._primitive.turn.height:.2f} m above it"
        self.feedback_message = (
            f"grasping at {np.round(self._decision.position, 3).tolist()} (Q {self._decision.q_value:.2f}){turned}"
        )
        return Status.RUNNING

    def _decide(
        self, policy: GraspPolicy, attention: AttentionCrop, q_maps: np.ndarray, heightmaps: HeightMaps
    ) -> GraspDecision:
        """The best grasp whose arm below the wrist clears the map; where its wrist does not (a small item beside
        a box as tall as the wrist above it: top-down, every yaw puts the wrist in the same place), the best
        whose wrist clears too, if the network values it at least :data:`WRIST_CLEAR_Q_FRACTION` as much.
        Otherwise the wrist grazes the box's edge (better than a grasp the network thinks worse, or none), but
        once per target: after such a grasp failed, only grasps whose wrist clears are taken."""
        assert self._map is not None
        robot, obstacle_distance, tried = self.ctx.robot, self._map.obstacle_distance, self._tried()
        self._wrist_over_edge = False
        self._decided_on = heightmaps
        low_enough = self._low_enough()
        seen = self._heightmaps
        arm_clear = feasibility(heightmaps, robot, obstacle_distance, seen=seen)
        best = policy.decide(
            attention, tried=tried, feasible=lambda grasp: low_enough(grasp) and arm_clear(grasp), q_maps=q_maps
        )
        walls = self._map.wall_heightmaps()
        wrist_only = feasibility(heightmaps, robot, obstacle_distance, wrist=True, seen=seen, wrist_heightmaps=walls)

        def wrist_clear(decision: GraspDecision) -> bool:
            return low_enough(decision) and wrist_only(decision)

        if not best.feasible or wrist_clear(best):
            return best
        grazed_before = any(grasp.wrist_over_edge for grasp in tried)
        floor = -np.inf if grazed_before else WRIST_CLEAR_Q_FRACTION * best.q_value
        clear = policy.decide(
            attention,
            tried=tried,
            feasible=lambda decision: decision.q_value >= floor and wrist_clear(decision),
            q_maps=q_maps,
        )
        if clear.feasible or grazed_before:
            return clear
        self._wrist_over_edge = True
        return best

    def _max_rise(self) -> float | None:
        """The ``max_rise`` limit in force: None without a target estimate or with the port at 0."""
        rise = float(self.get("max_rise"))
        return rise if self._target is not None and rise > 0.0 else None

    def _low_enough(self) -> Callable[[GraspDecision], bool]:
        """Whether a grasp closes at most ``max_rise`` above the target's estimate (no limit: any)."""
        rise = self._max_rise()
        if rise is None or self._target is None:
            return lambda decision: True
        highest = float(self._target.position[2]) + rise
        return lambda decision: float(decision.position[2]) <= highest

    def _look_down_steps(self) -> list[Step] | None:
        """The lift and the move to a view straight down over the target; None where the map puts something in
        their way: on the lift's straight line (:func:`way_clear`) or on the joint move to the view
        (:func:`joint_move_clear`; stress multi_pile seed 411: the forearm swept through a divider)."""
        assert self._decision is not None and self._map is not None
        robot, distance = self.ctx.robot, self._map.obstacle_distance
        over = (self._target or self._decision).position[:2]
        steps = look_down_steps(robot, over, float(self.get("look_height")))
        poses = [top_down_pose(step.position, step.yaw) for step in steps if isinstance(step, ToolMove)]
        if not way_clear(robot, distance, poses[:-1]):
            return None
        start: np.ndarray | None = None
        q: np.ndarray | None = robot.joint_positions()
        for pose in poses:
            start, q = q, robot.solve_ik(pose, seed=q)
            if q is None:
                return steps  # out of reach: the script stops there and the grasp is decided from where it is
        assert start is not None and q is not None
        return steps if joint_move_clear(robot, distance, q, q_from=start) else None

    def _look_down(self, steps: list[Step], why: str) -> Status:
        """Lift and look straight down over the target before refusing, or before a grasp whose wrist passes over
        a box's edge: the gap between a target and the box beside it, or a box's top, may only have been seen from
        the side (the look down is not an attempt)."""
        self._look = MotionScript(self.ctx.robot, steps)
        self._look_reason = why
        self.ctx.metrics.add("grasp_look_downs")
        self.feedback_message = f"{why}: looking down over the target"
        return Status.RUNNING

    def _advance_look(self) -> Status:
        """RUNNING while the look down moves; then a fresh frame and a new decision (``_start``), also where the
        look down was out of reach."""
        assert self._look is not None
        status = self._look.advance()
        if status == Status.RUNNING:
            self.feedback_message = f"{self._look_reason}: {self._look.current}"
            return status
        if status == Status.FAILURE:  # out of reach there (near the base axis): decide from where the arm is
            self.ctx.metrics.add("grasp_look_downs_failed")
        self._look, self._looked = None, True
        return self._start()

    def _tried(self) -> list[TriedGrasp]:
        """This target's grasps that lifted nothing so far (the ``tried`` port, read back)."""
        tried: dict[str, list[TriedGrasp]] = self.get("tried") if self.has("tried") else {}
        return list(tried.get(tried_key(self._epc), []))

    def update(self) -> Status:
        if self._look is not None:
            return self._advance_look()
        if self._primitive is None:
            return self._start() if self._job is None else self._await_evaluation()
        primitive = self._primitive
        if primitive.phase == "close" and self._epc and len(self._reads) < int(self.get("reads")):
            estimate = self.ctx.rfid.locate(self._epc)
            if estimate is not None:
                self._reads.append(estimate)
        if primitive.tick():
            self.feedback_message = f"grasp: {primitive.phase}"
            return Status.RUNNING
        outcome = primitive.outcome
        assert outcome is not None and self._decision is not None
        self.ctx.metrics.add("grasp_attempts")
        report = GraspReport(
            policy=str(self.get("policy")),
            epc=self._epc,
            holding=outcome.holding,
            reason=outcome.reason,
            decision=self._decision,
            tool_lift_start=outcome.tool_lift_start,
            tool_lift_end=outcome.tool_lift_end,
            reads_before_lift=list(self._reads),
            estimate_before=self._target,
        )
        self.set("report", report)
        if outcome.holding:
            self.ctx.metrics.add("grasp_successes")
            self.feedback_message = f"lifted something (jaw opening {outcome.opening * 1000:.0f} mm)"
            return Status.SUCCESS
        from rfgrasp_bt.grasping.policy import TriedGrasp

        self.ctx.metrics.add(f"{GRASP_FAILURES_METRIC}/{outcome.failure}")
        if outcome.failure == "nothing_held":
            # Jaws that read empty may still pinch a thin fold of a cover, which would hang from them into every
            # later view and grasp (stress soft_cover 1165: ten grasps refused with the cover in the jaws).
            self.ctx.robot.command_gripper(GRIPPER_OPEN)
        failed = TriedGrasp(self._decision.position[:2].copy(), self._decision.rotation, self._wrist_over_edge)
        remember_tried(self, self._epc, failed)
        self.feedback_message = f"grasp failed: {outcome.reason}"
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        job = getattr(self, "_job", None)
        if job is not None:  # halted while the worker evaluates: its result is dropped
            job.cancel()
            self._job = None
        primitive = getattr(self, "_primitive", None)
        moving = getattr(self, "_look", None) is not None or (primitive is not None and primitive.running)
        if self.halted(new_status) and moving:
            self.ctx.robot.stop()


@register_skill
class VerifyRFIDMoved(Skill):
    """SUCCESS when the tag's RF estimate moved with the end-effector during the reported grasp's lift
    (a Mahalanobis test on RF reads, no ground truth); FAILURE otherwise, e.g. a neighbour was lifted.

    The test takes the reads after the lift that agree with each other (:func:`agreeing_reads`), reading on
    while fewer than ``agreeing`` do: under multipath most reads can be biased, each its own way. It reads on
    too while the reads fit both a lift with the tool and a tag at rest, or favour one by less than
    :data:`~rfgrasp_bt.grasping.verification.DECISIVE_ODDS`, up to ``max_reads``, and then takes the chi-square
    verdict: more reads narrow the fused estimate (stress soft_cover seed 331: the target lifted 15 cm read 10 cm up
    from four reads, as likely at rest, and was set aside; multi_pile 1089: a heap item lifted beside the target at
    rest read as a lift from three biased reads).
    """

    NAME = "verify_rfid_moved"
    CONDITION = True
    PORTS = {
        "tag": InputPort(str, "", doc="EPC to check; empty = the tag the report's grasp attended to"),
        "reads": InputPort(int, 4, doc="RF reads after the lift (one per tick), at least"),
        "agreeing": InputPort(int, 3, doc="of those, the fewest that must agree with each other (multipath)"),
        "max_reads": InputPort(int, 16, doc="reads after the lift at most, while too few agree or both verdicts fit"),
        "confidence": InputPort(float, 0.99, doc="chi-square confidence of the test"),
        "report": InputPort(GraspReport, doc="the grasp attempt to verify (attempt_grasp's report)", key=GRASP_REPORT),
    }
    PRELOAD = ("rfgrasp_bt.grasping.verification",)

    def initialise(self) -> None:
        self._reads: list[TagEstimate] = []
        self._misses = 0

    def update(self) -> Status:
        report: GraspReport | None = self.get("report") if self.has("report") else None
        if report is None:
            self.feedback_message = "no grasp attempt to verify"
            return Status.FAILURE
        epc = str(self.get("tag")) or report.epc
        if not epc:
            self.feedback_message = "no tag to verify: give 'tag' (the last grasp had no RF target)"
            return Status.FAILURE
        if not report.reads_before_lift or (report.epc and epc != report.epc):
            self.feedback_message = f"no RF reads of {epc} from before the lift"
            return Status.FAILURE
        estimate = self.ctx.rfid.locate(epc)
        if estimate is None:
            self._misses += 1
            if self._misses > 3 * int(self.get("reads")):
                self.feedback_message = f"tag {epc} not read after the lift"
                return Status.FAILURE
            return Status.RUNNING
        self._reads.append(estimate)
        if len(self._reads) < int(self.get("reads")):
            self.feedback_message = f"reading {epc} ({len(self._reads)}/{self.get('reads')})"
            return Status.RUNNING
        from rfgrasp_bt.grasping.verification import agreeing_reads, fuse_with_scatter, moved_with_tool, with_prior

        agreeing = agreeing_reads(self._reads)
        if len(agreeing) < int(self.get("agreeing")):
            if len(self._reads) < int(self.get("max_reads")):
                self.feedback_message = f"reading {epc}: {len(agreeing)} of {len(self._reads)} reads agree"
                return Status.RUNNING
            self.feedback_message = (
                f"no verdict on {epc}: at most {len(agreeing)} of {len(self._reads)} RF reads after the lift agree "
                f"with each other (need {self.get('agreeing')}; multipath)"
            )
            return Status.FAILURE
        test = moved_with_tool(
            with_prior(fuse_with_scatter(report.reads_before_lift), report.estimate_before),
            fuse_with_scatter(agreeing),
            report.tool_lift_end - report.tool_lift_start,
            float(self.get("confidence")),
        )
        left_out = len(agreeing) < len(self._reads)
        agreement = f" ({len(agreeing)} of {len(self._reads)} reads after the lift agree)" if left_out else ""
        self.feedback_message = test.describe() + agreement
        if not test.settled and len(self._reads) < int(self.get("max_reads")):
            self.feedback_message = f"reading {epc}: {len(self._reads)} reads do not decide between a lift and rest"
            return Status.RUNNING
        return Status.SUCCESS if test.moved_with_tool else Status.FAILURE
