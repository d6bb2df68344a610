"""What one trial is (:class:`TrialSpec`) and what it produced (:class:`TrialResult`).

A trial is a pure, seeded function of its spec, so the same spec gives the same result on any worker
or backend. Both types round-trip through plain JSON: specs travel to worker processes and Ray tasks
as dicts, results are stored one JSON line each.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields
from typing import Any

__all__ = ["TrialSpec", "TrialResult", "TIMING_FIELDS"]

#: Measured (not simulated) quantities: they differ from run to run and machine to machine, so they
#: are left out when results are compared for identity.
TIMING_FIELDS: frozenset[str] = frozenset({"wall_time", "planning_time", "tick_latency_p99", "tick_latency_max"})


@dataclass(frozen=True)
class TrialSpec:
    """One system on one scenario with one seed.

    ``kind`` selects the trial function: ``tree`` runs a behaviour tree in the simulated world;
    ``synthetic`` is a tiny deterministic stand-in that exercises the harness itself (tests, dry runs).
    ``scenario`` is ``{"generate": {...}}`` (the paper's seeded generator) or ``{"file": path}``.
    """

    suite: str
    system: str
    label: str
    kind: str
    scenario_name: str
    scenario: dict[str, Any]
    seed: int
    tree: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    #: Completion limits (``rfgrasp_bt.config.TaskLimits`` fields).
    limits: dict[str, Any] = field(default_factory=dict)
    #: Runtime limits passed to the tree runner (max ticks, simulated and wall time).
    run_limits: dict[str, Any] = field(default_factory=dict)
    #: How the trial is judged from ground truth: ``target_lifted`` or ``targets_in_place``.
    success: str = "target_lifted"
    #: Run the tree in real time (:mod:`rfgrasp_bt.realtime`): it ticks at the world's rate in wall-clock
    #: time and compute counts against simulated time. Left out of :meth:`to_dict` when false, so the ids
    #: of lock-step trials do not change.
    realtime: bool = False

    @property
    def trial_id(self) -> str:
        """Readable and unique: ``system/scenario/seed`` plus a digest of everything else in the spec.

        A changed parameter, tree or limit gives a new id, so ``--resume`` never mixes in results of a
        differently configured trial; the display label and the suite's name are left out.
        """
        what_runs = {k: v for k, v in self.to_dict().items() if k not in ("label", "suite")}
        digest = hashlib.sha256(json.dumps(what_runs, sort_keys=True).encode()).hexdigest()[:10]
        return f"{self.system}/{self.scenario_name}/{self.seed}-{digest}"

    @property
    def occlusions_distractors(self) -> tuple[int, int] | None:
        """(M, N) for generated paper-grid scenarios, else None."""
        gen = self.scenario.get("generate")
        if isinstance(gen, dict) and "occlusions" in gen and "distractors" in gen:
            return int(gen["occlusions"]), int(gen["distractors"])
        return None

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        if not self.realtime:
            del data["realtime"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialSpec:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass(frozen=True)
class TrialResult:
    """The metrics of one finished trial, as the paper defines them (Sec. VI).

    ``completed``: the target was grasped (judged from the world's ground truth) before
    ``max_grasp_attempts`` grasp attempts and ``exploration_budget`` metres of exploration travel.
    ``travelled_distance``: the gripper tip's path length until the run ended (the trees end once the
    target is grasped). ``collisions``: contacts that began between a robot link and anything but
    the fingers on objects and the item the jaws hold (a real arm would protective-stop); a soft cover
    touched so is a ``cover_touches`` instead.
    ``exploration_succeeded``: exploration ended with the target located within the budget; grasp
    efficiency is computed over those trials only.
    """

    trial_id: str
    spec: dict[str, Any]
    completed: bool
    status: str
    travelled_distance: float
    exploration_distance: float
    exploration_succeeded: bool
    grasp_attempts: int
    grasp_successes: int
    replans: int
    ticks: int
    sim_time: float
    wall_time: float
    planning_time: float
    failure: str | None = None
    recording: str | None = None
    #: Contacts that began between a robot link and anything but grasp contacts, the item in the jaws and covers.
    collisions: int = 0
    #: Contacts that began between a soft cover and a robot link other than the fingers (a cloth yields).
    cover_touches: int = 0
    #: Grasps that held nothing, by why (``GraspOutcome.failure``), and ``refused``: decisions where no grasp
    #: cleared the map (no attempt).
    grasp_failures: dict[str, int] = field(default_factory=dict)
    #: Exceptions raised inside skills (each one its node's FAILURE; the tree may have recovered).
    skill_exceptions: int = 0
    #: What the scene generator recorded (start-frame green pixels, travel lower bound, start camera, ...).
    scene: dict[str, Any] = field(default_factory=dict)
    #: Real-time trials: the tick latency (s) at the 99th percentile and the longest tick.
    tick_latency_p99: float | None = None
    tick_latency_max: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialResult:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    @property
    def trial_spec(self) -> TrialSpec:
        return TrialSpec.from_dict(self.spec)

    def outcome(self) -> dict[str, Any]:
        """Everything but the measured timings: what must be identical across backends and reruns."""
        return {k: v for k, v in self.to_dict().items() if k not in TIMING_FIELDS}
