"""Where trials run: local worker processes (default) or Ray tasks on a Ray cluster.

Both executors take the same trial function (``run_trial`` unless a caller injects another picklable,
module-level one) and yield each :class:`TrialResult` as its trial finishes, in completion order.
Trials are independent and seeded, so the results do not depend on the executor; only their order
and the measured timings do.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Protocol

from .spec import TrialResult, TrialSpec
from .trial import recording_name, run_trial

__all__ = ["Executor", "LocalExecutor", "RayExecutor", "TrialFunction", "make_executor"]

TrialFunction = Callable[..., TrialResult]


class Executor(Protocol):
    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]: ...

    def close(self) -> None: ...


def run_logged(trial_fn: TrialFunction, spec: dict[str, Any], out_dir: str, record: bool) -> TrialResult:
    """Run a trial in a worker with its stdout and stderr (solver banners, warnings) going to
    ``out_dir/logs/<trial>.log`` instead of the terminal, where the progress bar is."""
    log_path = Path(out_dir) / "logs" / (Path(recording_name(TrialSpec.from_dict(spec))).stem + ".log")
    log_path.parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log_path, "w", encoding="utf-8") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            return trial_fn(spec, out_dir, record)
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


class LocalExecutor:
    """``workers`` spawned processes on this machine; a fresh one for every tree trial.

    A fresh process per tree trial means no module-level state (a cached planner, a loaded network,
    a pybullet client) carries over from one trial to the next, so a result cannot depend on which
    trials ran before it in the same worker; the start-up is small next to a trial. Synthetic trials
    keep no state and share workers.
    """

    def __init__(self, workers: int = 1, trial_fn: TrialFunction = run_trial) -> None:
        self.workers = max(1, workers)
        self.trial_fn = trial_fn
        self._pool: ProcessPoolExecutor | None = None

    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]:
        if not specs:
            return
        self._pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
            max_tasks_per_child=1 if _needs_fresh_process(specs) else None,
        )
        pending: set[Future[TrialResult]] = {
            self._pool.submit(run_logged, self.trial_fn, spec.to_dict(), out_dir, record) for spec in specs
        }
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor:
    """Each trial is one Ray task (one CPU; tree trials in a worker used for that task only, as locally).

    Ray is imported here only: it is an optional extra.

    An already initialised Ray is used as it is. Otherwise ``address`` joins an existing cluster
    (``ray://...`` or ``HOST:PORT``; its nodes need rfgrasp-bt installed), and without it a local
    single-node cluster with ``num_cpus`` CPUs and no dashboard is started here and shut down again on
    :meth:`close`. (Ray 2.60 maps a loopback node address to the host's address, so its servers listen
    on the host's interfaces even for a local cluster.)
    """

    def __init__(
        self, address: str | None = None, num_cpus: int | None = None, trial_fn: TrialFunction = run_trial
    ) -> None:
        try:
            import ray
        except ImportError as exc:  # pragma: no cover - ray is installed in the dev environment
            raise RuntimeError("the Ray backend needs ray: pip install 'rfgrasp-bt[ray]'") from exc
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
            self._started = True
        self.trial_fn = trial_fn
        self._fresh: Any = ray.remote(num_cpus=1, max_retries=0, max_calls=1)(run_logged)
        self._shared: Any = ray.remote(num_cpus=1, max_retries=0)(run_logged)

    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]:
        ray = self._ray
        remote = self._fresh if _needs_fresh_process(specs) else self._shared
        pending = [remote.remote(self.trial_fn, spec.to_dict(), out_dir, record) for spec in specs]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    yield ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


def _needs_fresh_process(specs: list[TrialSpec]) -> bool:
    return any(spec.kind != "synthetic" for spec in specs)


def make_executor(
    backend: str, workers: int, ray_address: str | None = None, trial_fn: TrialFunction = run_trial
) -> Executor:
    if backend == "local":
        return LocalExecutor(workers, trial_fn)
    if backend == "ray":
        return RayExecutor(ray_address, num_cpus=workers if not ray_address else None, trial_fn=trial_fn)
    raise ValueError(f"unknown backend {backend!r} (local or ray)")
