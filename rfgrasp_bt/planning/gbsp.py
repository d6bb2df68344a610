"""RF-biased Gaussian belief-space trajectory optimisation (the paper's Sec. IV, eq. (1)) in casadi.

Decision variables are the joint steps ``u_0 .. u_{T-1}`` (``u_T = 0``, ``x_{t+1} = x_t + u_t``, so the
joint trajectory is their running sum: single shooting). The cost is
``alpha * sum ||u_t||^2 + sum_t sum_m beta_t^m tr(Sigma_t^m)`` with the covariances propagated by the
EKF of :mod:`rfgrasp_bt.planning.belief`; with RF on, ``beta^1`` (the tag's region) is much larger than
the others and grows over time. Constraints: joint limits, per-step joint limits (velocity), and the
arm's collision spheres above the table and outside every obstacle box.

Solver: casadi ``sqpmethod`` (limited-memory BFGS, qpOASES QPs), the fastest here (see
``benchmarks/bench_planning.py``); ``ipopt`` (L-BFGS) is a config switch. The problem is built once per
(regions, boxes) shape as an SX graph and cached per process (regions are padded to ``max_regions``; a
problem carries the scene's own box count, :func:`box_count`); each planner owns its solver instances, handed the
constraint Jacobian assembled from one Jacobian per time step (casadi's own, to the bit, at half the cost). The
solver starts from a feasible guess (the seed clipped to the constraints, or the previous plan shifted by the executed
steps), the sigmoid slope is raised in an outer loop (each stage warm-started) until the soft model
is close to the 0/1 one (Kahn et al. 2015), and an unconverged but feasible iterate is accepted
(anytime, receding horizon). Bounds the start itself breaks are relaxed to "no worse than now". A plan that
takes the elbow below the shoulder (``PlannerConfig.shoulder_lift_range``) is solved once more with that range
as a bound.
When the solver raises or returns an infeasible trajectory, or its result costs more than the seed,
the planner returns the seed clipped to the constraints and says so (``PlanResult.used_fallback``,
``message``).

Simplified with respect to Kahn et al.: no particle belief truncation during execution (the real
map is re-fused and the Gaussians re-extracted at every replan instead); no trust-region SQP of
their own (casadi's line-search SQP).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import casadi as ca
import numpy as np

from ..config import WORKSPACE
from ..interfaces import TagEstimate
from ..kinematics import UR5E, ArmModel, camera_pose
from .belief import CameraModel, box_distance, ekf_update_eigenvalues, visibility
from .obstacles import BOX_ROWS, ObstacleBox, boxes_matrix
from .seed import clear_viewpoint, over_the_top, straight_line_seed
from .symbolic_kinematics import SymbolicArm, symbolic_frames

__all__ = ["PlannerConfig", "PlanResult", "GBSPPlanner", "RegionLike", "box_count"]

_HARD_SLOPE = 1e4  # a sigmoid this steep is the 0/1 visibility indicator, for reporting


class RegionLike(Protocol):
    """What the planner reads from a perception ``OccludedRegion``."""

    mean: np.ndarray
    covariance: np.ndarray


@dataclass(frozen=True)
class PlannerConfig:
    """Weights, limits and solver settings of the servoing planner."""

    horizon: int = 10
    #: eq. (1) alpha: control effort (per rad^2 of joint step).
    alpha: float = 1.0
    #: eq. (1) beta^1 (tag's region) at full strength, and beta^m of every other region (RF on).
    beta_target: float = 2000.0
    beta_other: float = 100.0
    #: Without RF every region gets the same weight.
    beta_uniform: float = 2000.0
    #: beta^1 starts at this fraction of beta_target and reaches it after ``beta_ramp_steps`` steps.
    beta_start_fraction: float = 0.3
    beta_ramp_steps: int = 30
    #: Largest joint step per planning step (rad): the velocity limit times the step duration.
    step_limit: float = 0.12
    #: Kept inside the arm's joint limits by this much (rad).
    joint_limit_margin: float = 0.05
    #: Range (rad) of joint 1, the UR's shoulder lift, that keeps the elbow above the shoulder ("elbow up"): a
    #: plan that leaves it is solved again with it as a bound (a start outside it may only move back toward it).
    #: An elbow below the shoulder sweeps the table beside and behind the base, where the wrist camera never
    #: looks (stress multi_pile 344: plans lowered the elbow onto a divider no frame had seen). Checked after the
    #: solve, not imposed on every one: plans that keep the elbow up stay as they were. None: no such check.
    shoulder_lift_range: tuple[float, float] | None = (-math.pi, 0.0)
    #: Clearance of every collision sphere from the table top and from obstacle boxes (m).
    table_margin: float = 0.02
    obstacle_margin: float = 0.02
    #: Virtual observation noise (m^2) at ``noise_range``; it grows with the squared range.
    noise: float = 3e-4
    noise_range: float = 0.35
    #: Sigmoid slopes of the visibility model (1/m), raised in this order until the model is sharp.
    slopes: tuple[float, ...] = (15.0, 45.0, 135.0)
    sharpness_tolerance: float = 0.1
    max_regions: int = 5
    max_boxes: int = 8
    #: Boxes within this distance (m) of a collision sphere where the arm stands go to the planner first.
    near_box_distance: float = 0.15
    line_samples: int = 4
    solver: str = "sqpmethod"  # "sqpmethod" (qpOASES, BFGS) or "ipopt" (L-BFGS)
    max_iterations: int = 20
    solver_options: dict[str, Any] = field(default_factory=dict)
    #: RF seed viewpoint: distance from the tag and lean toward the robot.
    standoff: float = 0.30
    lean: float = 0.35


@dataclass
class PlanResult:
    """One solve: the trajectory to execute and what the solver did."""

    joint_trajectory: np.ndarray  # (T + 1, 6) x_0 .. x_T
    controls: np.ndarray  # (T + 1, 6) u_0 .. u_T (u_T = 0)
    cost: float  # predicted cost of the returned trajectory (sharpest slope used)
    seed_cost: float  # predicted cost of the seed under the same model
    cost_terms: dict[str, float]  # "control", "uncertainty"
    predicted_traces: np.ndarray  # (T + 1, M) tr(Sigma_t^m), 0/1 visibility, regions in input order
    seed_traces: np.ndarray  # (T + 1, M)
    seed_trajectory: np.ndarray  # (T + 1, 6)
    camera_path: np.ndarray  # (T + 1, 3) camera positions along the plan
    status: str
    iterations: int
    solve_time: float  # s, wall time of the whole plan() call
    used_fallback: bool
    message: str
    slope: float
    target_index: int | None  # index of the tag's region in the input list

    @property
    def horizon(self) -> int:
        return len(self.controls) - 1


@dataclass
class _Problem:
    nlp: ca.Function  # (x, p) -> (f, g), x in units of the step limit
    jac_g: ca.Function  # (x, p) -> (g, dg/dx): casadi's own Jacobian of nlp to the bit, at half the cost
    jac_fg: ca.Function  # (x, p) -> (f, df/dx, g, dg/dx), the same for sqpmethod
    evaluate: ca.Function | _Memoised  # (U, P) -> (control cost, uncertainty cost, traces (M x T+1), g)
    lbg: np.ndarray
    ubg: np.ndarray
    block: int  # constraints per time step


@dataclass(frozen=True)
class _Parameters:
    """The problem's numeric parameters for one plan() call; :meth:`vector` adds the visibility slope."""

    q0: np.ndarray  # (6,)
    means: np.ndarray  # (3, M) region means (padding regions far below the table)
    lam0: np.ndarray  # (3, M) eigenvalues of the region covariances
    betas: np.ndarray  # (M, T) weights beta_t^m
    boxes: np.ndarray  # boxes_matrix(boxes, B)
    skip: np.ndarray  # (M, B) 1 where a region lies inside a box (not an occlusion)

    def vector(self, slope: float) -> np.ndarray:
        """The parameter vector at ``slope``, in casadi's column-major vec() order."""
        return np.concatenate(
            [
                self.q0,
                self.means.ravel(order="F"),
                self.lam0.ravel(order="F"),
                self.betas.ravel(order="F"),
                self.boxes.ravel(order="F"),
                self.skip.ravel(order="F"),
                [slope],
            ]
        )


@dataclass(frozen=True)
class _Setup:
    """What one plan() call solves: the problem, its parameters and bounds, and the seed to fall back on."""

    problem: _Problem
    solver: ca.Function
    params: _Parameters
    bounds: tuple[np.ndarray, np.ndarray]  # (lbg, ubg), relaxed where the start breaks them
    relaxed: int  # bounds the start breaks, relaxed to no-worse-than-now
    seed: np.ndarray  # (T + 1, 6) seed trajectory
    seed_x: np.ndarray  # the seed's controls, flattened
    fallback_x: np.ndarray  # the seed clipped to the constraints
    order: list[int]  # the caller's region index of each planned region
    n_regions: int  # regions the caller gave
    target_index: int | None


@dataclass(frozen=True)
class _Start:
    """Where a slope continuation starts: a guess, its multipliers (None: cold) and the slopes to go through."""

    x: np.ndarray
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    slopes: list[float]


@dataclass
class _Stage:
    """Where a slope continuation got to: the last feasible iterate (None: none) and its multipliers."""

    x: np.ndarray | None
    slope: float
    status: str = "not run"
    iterations: int = 0
    failure: str = ""
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None


@dataclass(frozen=True)
class _WarmStart:
    """The previous plan, kept so the next solve can start from it shifted by the executed steps."""

    controls: np.ndarray  # (T, 6)
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    slope: float


@dataclass(frozen=True)
class _Choice:
    """The trajectory plan() returns (the optimised one, or the clipped seed) and what to say about it."""

    x: np.ndarray
    used_fallback: bool
    message: str
    status: str
    iterations: int
    slope: float


class _Memoised:
    """A casadi function that evaluates each distinct numeric input once.

    One ``plan()`` call evaluates the same (trajectory, parameters) pairs several times (feasibility,
    cost, sharpness, the result's figures), each a pass over the whole belief graph.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._results: dict[tuple[bytes, ...], Any] = {}

    def __call__(self, *args: np.ndarray) -> Any:
        key = tuple(np.asarray(a, dtype=float).tobytes() for a in args)
        if key not in self._results:
            self._results[key] = self.function(*args)
        return self._results[key]


#: Built problems, shared by every planner of the process (building one takes seconds; solving, ms).
#: Solvers are not shared: a solver keeps QP hot-start state between calls, so each planner owns its
#: own and :meth:`GBSPPlanner.reset` replaces them, which makes every search reproducible.
_PROBLEMS: dict[tuple[Any, ...], _Problem] = {}


class GBSPPlanner:
    """Plans a joint trajectory for the wrist camera that shrinks the occluded regions' uncertainty."""

    def __init__(
        self,
        config: PlannerConfig | None = None,
        camera: CameraModel | None = None,
        arm: ArmModel = UR5E,
        base: np.ndarray | None = None,
    ) -> None:
        self.config = config or PlannerConfig()
        self.camera = camera or CameraModel()
        self.arm = arm
        self.base = WORKSPACE.base_pose() if base is None else np.asarray(base, dtype=float)
        self._arm_sym = SymbolicArm(arm, self.base)
        self._previous: _WarmStart | None = None
        self._solvers: dict[tuple[int, int], ca.Function] = {}
        self.lower = arm.lower_limits + self.config.joint_limit_margin
        self.upper = arm.upper_limits - self.config.joint_limit_margin

    # Problem construction -------------------------------------------------------------------------

    def _problem(self, n_regions: int, n_boxes: int) -> _Problem:
        key = (repr(self.config), self.camera, self.arm.name, self.base.tobytes(), n_regions, n_boxes)
        if key not in _PROBLEMS:
            _PROBLEMS[key] = self._build(n_regions, n_boxes)
        return _PROBLEMS[key]

    def _step_function(self, M: int, B: int) -> ca.Function:
        """One time step as an SX function: (q, Sigma eigenvalues, parameters) -> (next eigenvalues, g_t, J_t).

        Built once in Python and called T times on SX symbols (casadi inlines the calls in C++), so the
        Python-side construction costs one step instead of T while the problem stays one fast SX graph.
        ``J_t`` is dg_t/dv at ``q + step_limit * v``, v = 0 (a joint step in units of the step limit, as
        the solver sees it): differentiated so, it takes the very operations casadi's forward AD of the
        whole problem takes, and gives its Jacobian to the bit (a plan's iterates amplify any rounding).
        """
        cfg, n = self.config, self.arm.dof
        q_start = ca.SX.sym("q", n)
        v = ca.SX.sym("v", n)
        q = q_start + cfg.step_limit * v
        lam = ca.SX.sym("lam", 3, M)
        means = ca.SX.sym("means", 3, M)
        boxes = ca.SX.sym("boxes", BOX_ROWS, B)
        skip = ca.SX.sym("skip", M, B)
        slope = ca.SX.sym("slope")
        frames = symbolic_frames(q, self.base, self.arm)
        cam = ca.mtimes(frames[-1], ca.DM(self.arm.flange_to_camera))
        columns = []
        for m in range(M):
            skips = [skip[m, b] for b in range(B)]
            delta = visibility(cam, means[:, m], boxes, slope, self.camera, cfg.line_samples, skips)
            noise = cfg.noise * (1.0 + ca.sumsqr(means[:, m] - cam[:3, 3]) / cfg.noise_range**2)
            columns.append(ekf_update_eigenvalues(lam[:, m], delta, noise))
        # Constraints of the state: joints, spheres above the table, spheres outside boxes.
        g = [q]
        centres = [ca.mtimes(frames[s.frame], ca.DM([*s.offset, 1.0]))[:3] for s in self._arm_sym.spheres]
        radii = self._arm_sym.sphere_radii
        g += [c[2] - r for c, r in zip(centres, radii, strict=True)]
        for b in range(B):
            g += [box_distance(c, boxes[:, b]) - r for c, r in zip(centres, radii, strict=True)]
        g_t = ca.vertcat(*g)
        outputs = ca.substitute([ca.horzcat(*columns), g_t, ca.jacobian(g_t, v)], [v], [ca.SX.zeros(n)])
        return ca.Function("step", [q_start, lam, means, boxes, skip, slope], outputs)

    def _build(self, M: int, B: int) -> _Problem:
        cfg, n, T = self.config, self.arm.dof, self.config.horizon
        step = self._step_function(M, B)
        U = ca.SX.sym("U", n, T)
        q0 = ca.SX.sym("q0", n)
        means = ca.SX.sym("means", 3, M)
        lam0 = ca.SX.sym("lam0", 3, M)
        betas = ca.SX.sym("betas", M, T)
        boxes = ca.SX.sym("boxes", BOX_ROWS, B)
        skip = ca.SX.sym("skip", M, B)
        slope = ca.SX.sym("slope")
        P = ca.vertcat(q0, ca.vec(means), ca.vec(lam0), ca.vec(betas), ca.vec(boxes), ca.vec(skip), slope)

        n_spheres = len(self._arm_sym.spheres)
        block = n + n_spheres * (1 + B)
        lbg_t = np.concatenate(
            [self.lower, np.full(n_spheres, cfg.table_margin), np.full(n_spheres * B, cfg.obstacle_margin)]
        )
        ubg_t = np.concatenate([self.upper, np.full(n_spheres * (1 + B), np.inf)])
        uncertainty = 0
        lam = lam0
        traces = [ca.sum1(lam0)]
        g = []
        g_jacobians = []  # dg_t/dq_t per step limit
        q = q0
        for t in range(T):
            q = q + U[:, t]
            lam, g_t, jac_t = step(q, lam, means, boxes, skip, slope)
            trace = ca.sum1(lam)
            traces.append(trace)
            uncertainty = uncertainty + ca.dot(betas[:, t], trace.T)
            g.append(g_t)
            g_jacobians.append(jac_t)
        g_all = ca.vertcat(*g)
        # g_t depends on the steps only through q_t = q_0 + u_0 + .. + u_t, so dg_t/du_s = dg_t/dq_t for
        # every s <= t: copies of one block. casadi's AD of g(u) propagates one direction per step and
        # joint through the whole graph (the Jacobian took half the solve); this differentiates each step once.
        zero = ca.SX(block, n)
        jac_all = ca.blockcat([[g_jacobians[t] if s <= t else zero for s in range(T)] for t in range(T)])
        control = ca.sumsqr(U) * cfg.alpha
        x = ca.vec(U)
        evaluate = ca.Function("evaluate", [x, P], [control, uncertainty, ca.vertcat(*traces), g_all])
        # The solver works on joint steps in units of the step limit (each in [-1, 1]): better scaled.
        v = ca.SX.sym("v", x.shape[0])
        f_v, g_v, jac_v = ca.Function("scaled", [x, P], [control + uncertainty, g_all, jac_all])(cfg.step_limit * v, P)
        nlp = ca.Function("nlp", [v, P], [f_v, g_v], ["x", "p"], ["f", "g"])
        jac_g = ca.Function("nlp_jac_g", [v, P], [g_v, jac_v])
        jac_fg = ca.Function("nlp_jac_fg", [v, P], [f_v, ca.gradient(f_v, v), g_v, jac_v])
        return _Problem(nlp, jac_g, jac_fg, evaluate, np.tile(lbg_t, T), np.tile(ubg_t, T), block)

    def _solver_options(self, problem: _Problem) -> dict[str, Any]:
        cfg = self.config
        if cfg.solver == "ipopt":
            opts: dict[str, Any] = {
                "jac_g": problem.jac_g,
                "ipopt.print_level": 0,
                "print_time": False,
                "ipopt.sb": "yes",
                "ipopt.hessian_approximation": "limited-memory",
                "ipopt.max_iter": cfg.max_iterations,
                "ipopt.tol": 1e-4,
                "ipopt.acceptable_tol": 1e-3,
            }
        elif cfg.solver == "sqpmethod":
            opts = {
                "jac_fg": problem.jac_fg,
                "qpsol": "qpoases",
                "qpsol_options": {"printLevel": "none", "error_on_fail": False},
                "hessian_approximation": "limited-memory",
                "max_iter": cfg.max_iterations,
                "print_header": False,
                "print_iteration": False,
                "print_status": False,
                "print_time": False,
                "error_on_fail": False,
                "tol_du": 1e-4,
                "tol_pr": 1e-6,
            }
        else:
            opts = {"print_time": False}
        opts.update(cfg.solver_options)
        return opts

    # Planning -------------------------------------------------------------------------------------

    def forget_plan(self) -> None:
        """Start a new search: the next plan is not warm-started from the previous one. The solvers stay, with
        their QP hot-start state (what earlier searches leave there moves plans by about 1e-11 rad)."""
        self._previous = None

    def reset(self) -> None:
        """Start afresh: forget the previous plan and the solvers' hot-start state.

        New solvers are built on first use (about 1 s per problem shape), so what follows gives the same
        result whatever this planner solved before.
        """
        self._previous = None
        self._solvers.clear()

    def _solver(self, n_regions: int, n_boxes: int) -> ca.Function:
        key = (n_regions, n_boxes)
        if key not in self._solvers:
            problem = self._problem(n_regions, n_boxes)
            opts = self._solver_options(problem)
            with _native_stdout_silenced():  # qpOASES prints its licence banner from C++ on creation
                self._solvers[key] = ca.nlpsol("gbsp", self.config.solver, problem.nlp, opts)
        return self._solvers[key]

    def plan(
        self,
        q0: np.ndarray,
        regions: Sequence[RegionLike],
        tag_estimate: TagEstimate | None = None,
        obstacles: Sequence[ObstacleBox] = (),
        rf_bias: bool = True,
        elapsed_steps: int = 0,
        executed_steps: int | None = None,
    ) -> PlanResult:
        """Optimise a T-step joint trajectory from ``q0``.

        ``regions`` are the occluded-region Gaussians (perception's ``OccludedRegion`` or anything with
        ``mean`` and ``covariance``); with ``rf_bias`` the one holding or nearest the tag (``is_target``
        when given) is the paper's m = 1. ``elapsed_steps`` (steps executed so far in this search) drives
        the growth of beta^1. ``executed_steps`` of the previous plan were executed since the last call:
        the previous solution shifted by that much warm-starts this one (None: no warm start).
        """
        started = time.perf_counter()
        q0 = np.asarray(q0, dtype=float)
        if rf_bias and tag_estimate is None:
            raise ValueError("rf_bias=True needs a tag estimate")
        setup = self._setup(q0, regions, tag_estimate if rf_bias else None, tag_estimate, obstacles, elapsed_steps)
        previous = self._previous
        choice = self._choose(setup, self._solve(setup, self._initial_guess(setup, executed_steps)))
        bounds = self._elbow_up_bounds(setup, q0)
        if bounds is not None and self._breaks_bounds(choice.x, q0, bounds):
            p = setup.params.vector(self.config.slopes[-1])
            fallback = self._clip_to_constraints(setup.problem, setup.seed, p, bounds)
            elbow_up = replace(setup, bounds=bounds, fallback_x=fallback)
            self._previous = previous  # the warm start of this call, not the plan just rejected
            choice = self._choose(elbow_up, self._solve(elbow_up, self._initial_guess(elbow_up, executed_steps)))
            choice = replace(choice, message=f"{choice.message}; solved again with the elbow kept up")
            setup = elbow_up
        return self._result(setup, choice, q0, started)

    def _setup(
        self,
        q0: np.ndarray,
        regions: Sequence[RegionLike],
        rf_tag: TagEstimate | None,
        tag_estimate: TagEstimate | None,
        obstacles: Sequence[ObstacleBox],
        elapsed_steps: int,
    ) -> _Setup:
        """The problem for these regions and boxes, its parameters, bounds and seed (``rf_tag``: RF on)."""
        cfg, T = self.config, self.config.horizon
        order, target_index = self._select_regions(regions, rf_tag)
        chosen = [regions[i] for i in order]
        M = cfg.max_regions  # padded with weightless regions: one problem shape serves every map
        boxes = self._select_boxes(obstacles, q0, chosen, tag_estimate)
        B = box_count(len(boxes), cfg.max_boxes)
        shared = self._problem(M, B)
        problem = replace(shared, evaluate=_Memoised(shared.evaluate))
        solver = self._solver(M, B)

        means, lam0 = np.zeros((3, M)), np.zeros((3, M))
        means[2, :] = -10.0
        for m, region in enumerate(chosen):
            means[:, m] = region.mean
            lam0[:, m] = np.clip(np.linalg.eigvalsh(np.asarray(region.covariance, dtype=float)), 0.0, None)
        betas = self._betas(M, rf_tag is not None and target_index is not None, elapsed_steps)
        betas[len(chosen) :] = 0.0
        skip = np.zeros((M, B))  # a region inside a box is hidden by it by construction: not an occlusion
        for m, region in enumerate(chosen):
            for b, box in enumerate(boxes):
                skip[m, b] = float(box.distance(region.mean) < 0.0)
        params = _Parameters(q0, means, lam0, betas, boxes_matrix(boxes, B), skip)

        # A start that already breaks a bound (the map grew a box next to the camera, a joint sits in its
        # margin) would make every trajectory infeasible: such a bound is relaxed to "no worse than now".
        g_start = np.asarray(problem.evaluate(np.zeros(T * self.arm.dof), params.vector(cfg.slopes[0]))[3]).ravel()
        bounds = (np.minimum(problem.lbg, g_start - 1e-4), np.maximum(problem.ubg, g_start + 1e-4))
        relaxed = int(np.count_nonzero(bounds[0] < problem.lbg) + np.count_nonzero(bounds[1] > problem.ubg)) // T

        seed = self._seed(q0, chosen, rf_tag, boxes)
        fallback_x = self._clip_to_constraints(problem, seed, params.vector(cfg.slopes[-1]), bounds)
        seed_x = np.diff(seed, axis=0).ravel()
        return _Setup(
            problem=problem,
            solver=solver,
            params=params,
            bounds=bounds,
            relaxed=relaxed,
            seed=seed,
            seed_x=seed_x,
            fallback_x=fallback_x,
            order=order,
            n_regions=len(regions),
            target_index=target_index,
        )

    def _lift_limits(self, q_start: np.ndarray, slack: float) -> tuple[float, float] | None:
        """The shoulder lift's allowed interval: ``shoulder_lift_range`` with its margin inside, widened to reach
        ``q_start`` (plus ``slack``) where the arm starts outside it; None without a range."""
        cfg = self.config
        if cfg.shoulder_lift_range is None:
            return None
        low, high = cfg.shoulder_lift_range
        start, margin = float(q_start[1]), cfg.joint_limit_margin
        return min(low + margin, start - slack), max(high - margin, start + slack)

    def keeps_elbow_up(self, q: np.ndarray, q_start: np.ndarray) -> bool:
        """Whether joints ``q`` keep the shoulder lift in ``shoulder_lift_range`` (its margin inside), or no further
        out than at ``q_start``: the test a plan's waypoints meet, for motions planned outside the optimiser."""
        limits = self._lift_limits(q_start, 0.0)
        return limits is None or limits[0] - 1e-6 <= float(q[1]) <= limits[1] + 1e-6

    def _elbow_up_bounds(self, setup: _Setup, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``setup``'s bounds with the shoulder lift of every step kept to :meth:`_lift_limits` (the start kept
        feasible by 1e-4, as a relaxed bound); None without a range."""
        limits = self._lift_limits(q0, 1e-4)
        if limits is None:
            return None
        rows = np.arange(self.config.horizon) * setup.problem.block + 1  # g_t starts with q_t: joint 1's rows
        lower, upper = setup.bounds[0].copy(), setup.bounds[1].copy()
        lower[rows] = np.maximum(lower[rows], limits[0])
        upper[rows] = np.minimum(upper[rows], limits[1])
        return lower, upper

    def _breaks_bounds(self, x: np.ndarray, q0: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]) -> bool:
        """Whether the joint positions of steps ``x`` leave the joint rows of ``bounds``."""
        n, T = self.arm.dof, self.config.horizon
        q = q0 + np.cumsum(x.reshape(T, n), axis=0)
        block = len(bounds[0]) // T
        lower, upper = bounds[0].reshape(T, block)[:, :n], bounds[1].reshape(T, block)[:, :n]
        return bool(np.any(q < lower - 1e-6) or np.any(q > upper + 1e-6))

    def _initial_guess(self, setup: _Setup, executed_steps: int | None) -> _Start:
        """Where the solver starts: a feasible guess.

        The seed clipped to the constraints (the raw seed when clipping leaves nothing of it), or the
        previous plan shifted by the executed steps when that still moves, is feasible and is cheaper
        (warm start at the previous slope). A plan that holds still is not continued: the next solve
        restarts the slope continuation, where gradients exist.
        """
        cfg, T, problem = self.config, self.config.horizon, setup.problem
        x_init = setup.fallback_x if np.any(setup.fallback_x) else setup.seed_x
        previous = self._previous
        cold = _Start(x_init, None, None, list(cfg.slopes))
        if previous is None or executed_steps is None:  # every problem of a planner has max_regions regions
            return cold
        k = min(executed_steps, T)
        prev_u = previous.controls
        candidate = np.vstack([prev_u[k:], np.zeros((k, prev_u.shape[1]))]).ravel()
        final = setup.params.vector(cfg.slopes[-1])
        moves = np.max(np.abs(candidate), initial=0.0) > 1e-3
        if (
            moves
            and self._feasible(problem, candidate, final, setup.bounds)
            and self._cost(problem, candidate, final) < self._cost(problem, setup.fallback_x, final)
        ):
            assert previous.lam_g is not None
            refit = _refit_blocks(previous.lam_g, len(previous.lam_g) // T, problem.block)
            lam_g = _shift_blocks(refit, k, problem.block)
            lam_x = _shift_blocks(previous.lam_x, k, self.arm.dof)
            return _Start(candidate, lam_g, lam_x, [previous.slope])
        return cold

    def _solve(self, setup: _Setup, start: _Start) -> _Stage:
        """The slope continuation from the initial guess; when it never gets feasible, once more from rest."""
        stage = self._continuation(setup, start)
        if stage.x is None and np.any(start.x):
            # The solver could not get feasible from the seed: once more from holding still (feasible),
            # where the soft slopes still give a direction to move in.
            rest = _Start(np.zeros_like(start.x), None, None, list(self.config.slopes))
            retry = self._continuation(setup, rest)
            retry.iterations += stage.iterations
            if retry.x is None:
                retry.failure = stage.failure
            stage = retry
        return stage

    def _choose(self, setup: _Setup, stage: _Stage) -> _Choice:
        """The optimised trajectory unless it failed or costs more than the clipped seed; remembers it."""
        problem, fallback_x = setup.problem, setup.fallback_x
        final_p = setup.params.vector(stage.slope)
        if stage.x is None:
            chosen_x, used_fallback, message = fallback_x, True, f"{stage.failure}; fell back to the clipped seed"
            self._previous = None
        else:
            self._previous = _WarmStart(stage.x.reshape(self.config.horizon, -1), stage.lam_g, stage.lam_x, stage.slope)
            if self._cost(problem, stage.x, final_p) > self._cost(problem, fallback_x, final_p) + 1e-9:
                chosen_x, used_fallback = fallback_x, True
                message = f"optimised trajectory ({stage.status}) costlier than the clipped seed; kept the seed"
            else:
                chosen_x, used_fallback = stage.x, False
                message = f"optimised ({stage.status}, {stage.iterations} iterations, slope {stage.slope:g})"
                if stage.failure:
                    message += f"; a sharper stage failed: {stage.failure}"
        if setup.relaxed:
            message += f"; {setup.relaxed} bound(s) the start breaks relaxed to no-worse-than-now"
        return _Choice(chosen_x, used_fallback, message, stage.status, stage.iterations, stage.slope)

    # Helpers ----------------------------------------------------------------------------------------

    def _continuation(self, setup: _Setup, start: _Start) -> _Stage:
        """Solve at each slope in turn, warm-starting each stage, until the soft model is sharp enough."""
        cfg, problem, solver, bounds = self.config, setup.problem, setup.solver, setup.bounds
        x_init, lam_g, lam_x = start.x, start.lam_g, start.lam_x
        stage = _Stage(x=None, slope=start.slopes[0], lam_g=lam_g, lam_x=lam_x)
        for slope in start.slopes:
            p = setup.params.vector(slope)
            args: dict[str, Any] = {
                "x0": x_init / cfg.step_limit,
                "p": p,
                "lbg": bounds[0],
                "ubg": bounds[1],
                "lbx": -1.0,
                "ubx": 1.0,
            }
            if lam_g is not None:
                args["lam_g0"], args["lam_x0"] = lam_g, lam_x
            try:
                sol = solver(**args)
            except RuntimeError as exc:  # casadi raises on evaluation errors (NaN, solver crash)
                stage.status, stage.failure = "exception", f"solver {cfg.solver} raised: {exc}"
                break
            stats = solver.stats()
            stage.status = status = str(stats.get("return_status", "unknown"))
            stage.iterations += int(stats.get("iter_count", 0))
            x = np.asarray(sol["x"]).ravel() * cfg.step_limit
            # An unconverged but feasible iterate is still a usable plan in a receding horizon (it is
            # compared with the seed by the caller); an infeasible or non-finite one is a failure.
            if not np.all(np.isfinite(x)) or not self._feasible(problem, x, p, bounds):
                stage.failure = f"solver {cfg.solver} returned an infeasible trajectory ({status})"
                break
            lam_g, lam_x = np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel()
            stage.x, stage.slope, stage.lam_g, stage.lam_x = x, slope, lam_g, lam_x
            x_init = x
            if self._sharp_enough(problem, x, p, setup.params.vector(_HARD_SLOPE)):
                break
        return stage

    def _select_regions(self, regions: Sequence[RegionLike], tag: TagEstimate | None) -> tuple[list[int], int | None]:
        """Region indices to plan for (the tag's first), and the tag's region index."""
        if not regions:
            return [], None
        traces = [float(np.trace(r.covariance)) for r in regions]
        target = None
        if tag is not None:
            flagged = [i for i, r in enumerate(regions) if getattr(r, "is_target", False)]
            if flagged:
                target = flagged[0]
            else:
                target = int(np.argmin([np.linalg.norm(np.asarray(r.mean) - tag.position) for r in regions]))
        others = sorted((i for i in range(len(regions)) if i != target), key=lambda i: -traces[i])
        order = ([target] if target is not None else []) + others
        return order[: self.config.max_regions], target

    def _select_boxes(
        self, obstacles: Sequence[ObstacleBox], q0: np.ndarray, regions: list, tag: TagEstimate | None
    ) -> list[ObstacleBox]:
        """The ``max_boxes`` boxes that matter: first those within ``near_box_distance`` of the arm where it
        stands (the plan's first steps can strike them), nearest first; then the ones nearest the camera, the
        regions and the tag (what hides the regions).

        Ranking by the camera and the regions alone dropped the wall the fingers stood beside when a pile's
        fragments crowded the regions (paper M3N10 seed 18: the plan drove the open jaws into it).
        """
        boxes = list(obstacles)
        if len(boxes) <= self.config.max_boxes:
            return boxes
        spheres = np.asarray(self._arm_sym.sphere_centres(q0)).T
        to_arm = [float(np.min(b.distances(spheres) - self._arm_sym.sphere_radii)) for b in boxes]
        anchors = np.array([camera_pose(q0, self.base, self.arm)[:3, 3], *(np.asarray(r.mean) for r in regions)])
        if tag is not None:
            anchors = np.vstack([anchors, tag.position])
        score = [float(np.min(b.distances(anchors))) for b in boxes]
        near = self.config.near_box_distance
        rank = [(0, d) if d <= near else (1, s) for d, s in zip(to_arm, score, strict=True)]
        order = sorted(range(len(boxes)), key=lambda i: rank[i])
        return [boxes[i] for i in order[: self.config.max_boxes]]

    def _betas(self, M: int, biased: bool, elapsed: int) -> np.ndarray:
        """beta_t^m for t = 1..T: RF on, the tag's region (m = 0 here) heavy and growing; else uniform."""
        cfg, T = self.config, self.config.horizon
        if not biased:
            return np.full((M, T), cfg.beta_uniform)
        betas = np.full((M, T), cfg.beta_other)
        ramp = np.clip((elapsed + np.arange(1, T + 1)) / max(cfg.beta_ramp_steps, 1), 0.0, 1.0)
        betas[0] = cfg.beta_target * (cfg.beta_start_fraction + (1.0 - cfg.beta_start_fraction) * ramp)
        return betas

    def _seed(
        self, q0: np.ndarray, regions: list, tag: TagEstimate | None, boxes: Sequence[ObstacleBox] = ()
    ) -> np.ndarray:
        """RF on: straight line toward a viewpoint that sees the tag past ``boxes``; off: toward the
        regions' centroid (or hold)."""
        cfg = self.config
        if tag is not None:
            aim = np.asarray(tag.position, dtype=float)
        elif regions:
            aim = np.mean([np.asarray(r.mean, dtype=float) for r in regions], axis=0)
        else:
            return np.repeat(q0[None], cfg.horizon + 1, axis=0)
        goal, via = self.seed_viewpoint(camera_pose(q0, self.base, self.arm), aim, boxes)
        seed = straight_line_seed(
            q0, goal, cfg.horizon, cfg.step_limit, self.base, self.arm, via=via if tag is not None else ()
        )
        return np.clip(seed, self.lower, self.upper)

    def seed_viewpoint(
        self, camera: np.ndarray, aim: np.ndarray, boxes: Sequence[ObstacleBox]
    ) -> tuple[np.ndarray, list[np.ndarray]]:
        """The seed's goal: a camera pose that sees ``aim`` past ``boxes``, and the via positions over them
        from ``camera`` (see :func:`~rfgrasp_bt.planning.seed.clear_viewpoint`, :func:`over_the_top`)."""
        goal = clear_viewpoint(aim, camera, boxes, self.config.standoff, self.config.lean, self.base)
        return goal, over_the_top(camera[:3, 3], goal[:3, 3], aim, boxes)

    def _cost(self, problem: _Problem, x: np.ndarray, p: np.ndarray) -> float:
        control, uncertainty, _, _ = problem.evaluate(x, p)
        return float(control) + float(uncertainty)

    def _feasible(self, problem: _Problem, x: np.ndarray, p: np.ndarray, bounds: tuple, tol: float = 1e-4) -> bool:
        g = np.asarray(problem.evaluate(x, p)[3]).ravel()
        steps_ok = np.all(np.abs(x) <= self.config.step_limit + tol)
        return bool(steps_ok and np.all(g >= bounds[0] - tol) and np.all(g <= bounds[1] + tol))

    def _sharp_enough(self, problem: _Problem, x: np.ndarray, p: np.ndarray, p_hard: np.ndarray) -> bool:
        """Kahn et al.'s stop test: the soft traces are close to those of the 0/1 visibility model."""
        soft = np.asarray(problem.evaluate(x, p)[2])
        hard = np.asarray(problem.evaluate(x, p_hard)[2])
        scale = np.maximum(hard[0], 1e-12)
        return bool(np.max(np.abs(soft - hard) / scale) < self.config.sharpness_tolerance)

    def _clip_to_constraints(
        self, problem: _Problem, trajectory: np.ndarray, p: np.ndarray, bounds: tuple
    ) -> np.ndarray:
        """Seed steps clipped to the step limit; from the first waypoint that breaks a constraint, hold."""
        T = self.config.horizon
        u = np.clip(np.diff(trajectory, axis=0), -self.config.step_limit, self.config.step_limit)
        g = np.asarray(problem.evaluate(u.T.ravel(order="F"), p)[3]).ravel().reshape(T, problem.block)
        lbg, ubg = bounds[0].reshape(T, problem.block), bounds[1].reshape(T, problem.block)
        bad = np.flatnonzero(np.any((g < lbg - 1e-6) | (g > ubg + 1e-6), axis=1))
        if len(bad):
            u[bad[0] :] = 0.0
        return u.ravel()

    def _result(self, setup: _Setup, choice: _Choice, q0: np.ndarray, started: float) -> PlanResult:
        T, n = self.config.horizon, self.arm.dof
        problem, x = setup.problem, choice.x
        p, p_hard = setup.params.vector(choice.slope), setup.params.vector(_HARD_SLOPE)
        U = x.reshape(T, n)
        controls = np.vstack([U, np.zeros((1, n))])
        trajectory = q0 + np.vstack([np.zeros((1, n)), np.cumsum(U, axis=0)])
        control, uncertainty, _, _ = problem.evaluate(x, p)

        def traces(xx: np.ndarray) -> np.ndarray:
            tr = np.asarray(problem.evaluate(xx, p_hard)[2]).reshape(T + 1, -1)
            out = np.full((T + 1, setup.n_regions), np.nan)
            for m, i in enumerate(setup.order):
                out[:, i] = tr[:, m]
            return out

        cams = np.array([camera_pose(qq, self.base, self.arm)[:3, 3] for qq in trajectory])
        return PlanResult(
            joint_trajectory=trajectory,
            controls=controls,
            cost=float(control) + float(uncertainty),
            seed_cost=self._cost(problem, setup.seed_x, p),
            cost_terms={"control": float(control), "uncertainty": float(uncertainty)},
            predicted_traces=traces(x),
            seed_traces=traces(setup.seed_x),
            seed_trajectory=setup.seed,
            camera_path=cams,
            status=choice.status,
            iterations=choice.iterations,
            solve_time=time.perf_counter() - started,
            used_fallback=choice.used_fallback,
            message=choice.message,
            slope=choice.slope,
            target_index=setup.target_index,
        )


@contextlib.contextmanager
def _native_stdout_silenced() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null meanwhile: C++ output would corrupt e.g. ``rfgrasp run --json``."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def box_count(count: int, cap: int) -> int:
    """The box count a problem is built for, for ``count`` boxes: their own (at least 1, at most ``cap``).

    Each box a problem carries costs its occlusion terms for every region and its distance to every arm sphere at
    each evaluation, a padding box far below the table as much as a real one: problems padded to 2, 4 or 8 boxes
    took 1.4x as long on five boxes. A shape costs about 1 s to build, once per process."""
    return max(1, min(count, cap))


def _refit_blocks(values: np.ndarray, block: int, new_block: int) -> np.ndarray:
    """Per-time-step blocks of multipliers from a problem with ``block`` constraints per step to one with
    ``new_block``: the joint and table rows, then the rows of the boxes both have; a box the new problem adds
    starts at 0 (as a padding box's did)."""
    if new_block == block:
        return values
    old = values.reshape(-1, block)
    out = np.zeros((old.shape[0], new_block))
    keep = min(block, new_block)
    out[:, :keep] = old[:, :keep]
    return out.ravel()


def _shift_blocks(values: np.ndarray, k: int, block: int) -> np.ndarray:
    """Shift per-time-step blocks of a multiplier vector k steps earlier, padding with zeros."""
    if k == 0:
        return values
    out = np.zeros_like(values)
    out[: len(values) - k * block] = values[k * block :]
    return out
