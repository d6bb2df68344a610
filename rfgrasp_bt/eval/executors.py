"""Where trials run: local worker processes (default) or Ray tasks on a Ray cluster.

Both executors take the same trial function (``run_trial`` unless a caller injects another picklable,
module-level one) and yield each :class:`TrialResult` as its trial finishes, in completion order.
Trials are independent and seeded, so the results do not depend on the executor; only their order
and the measured timings do. A worker writes nothing where the sweep's output goes: it sends back the
result with the trial's log and recording as bytes (:class:`TrialOutput`), and the driver writes them
under ``out_dir`` (atomically), as it alone writes ``results.jsonl``.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from .spec import TrialResult, TrialSpec
from .store import atomic_write_bytes
from .trial import recording_name, run_trial

__all__ = ["Executor", "LocalExecutor", "RayExecutor", "TrialFunction", "TrialOutput", "TrialsLost", "make_executor"]

TrialFunction = Callable[..., TrialResult]


class Executor(Protocol):
    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]: ...

    def close(self) -> None: ...


class TrialsLost(RuntimeError):
    """Trials whose worker or node kept dying, past every retry: not stored, so ``--resume`` reruns them."""

    def __init__(self, trial_ids: list[str], reason: str) -> None:
        super().__init__(f"{len(trial_ids)} trial(s) lost ({reason}); rerun with --resume: {', '.join(trial_ids)}")
        self.trial_ids = trial_ids


@dataclass(frozen=True)
class TrialOutput:
    """What a worker sends back: the result, the trial's stdout and stderr, and its recording."""

    result: TrialResult
    log: bytes
    recording: bytes | None


def log_name(spec: TrialSpec) -> str:
    """Where a trial's stdout and stderr go, relative to the output folder."""
    return f"logs/{Path(recording_name(spec)).stem}.log"


def run_captured(trial_fn: TrialFunction, spec: dict[str, Any], record: bool) -> TrialOutput:
    """Run a trial in a worker, in a scratch folder, with its stdout and stderr (solver banners,
    warnings) captured instead of reaching the terminal, where the progress bar is."""
    with tempfile.TemporaryDirectory(prefix="rfgrasp-trial-") as scratch:
        log_path = Path(scratch) / "trial.log"
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        with open(log_path, "wb") as log:
            os.dup2(log.fileno(), 1)
            os.dup2(log.fileno(), 2)
            try:
                result = trial_fn(spec, scratch, record)
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                os.close(saved[0])
                os.close(saved[1])
        recording = Path(scratch) / result.recording if result.recording else None
        data = recording.read_bytes() if recording is not None and recording.is_file() else None
        return TrialOutput(result, log_path.read_bytes(), data)


def deliver(output: TrialOutput, out_dir: str) -> TrialResult:
    """Write a finished trial's log and recording under ``out_dir`` on the driver; return its result."""
    out = Path(out_dir)
    atomic_write_bytes(out / log_name(output.result.trial_spec), output.log)
    if output.recording is not None and output.result.recording:
        atomic_write_bytes(out / output.result.recording, output.recording)
    return output.result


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
        pending: set[Future[TrialOutput]] = {
            self._pool.submit(run_captured, self.trial_fn, spec.to_dict(), record) for spec in specs
        }
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield deliver(future.result(), out_dir)
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor:
    """Each trial is one Ray task (one CPU; tree trials in a worker used for that task only, as locally).

    Ray is imported here only: it is an optional extra. Token authentication is always on
    (:func:`~.raycluster.require_token_auth`). An already initialised Ray is used as it is.
    Otherwise ``address`` joins an existing cluster (``HOST:PORT``), and without it a local
    single-node cluster with ``num_cpus`` CPUs is started here (:func:`~.raycluster.start_local`)
    and shut down again on :meth:`close`.

    Joining a cluster, this installed package travels with the job as Ray ``py_modules``
    (:class:`~.raycluster.StagedPackage`), so nodes need no rfgrasp-bt; ``install_dependencies`` also
    has Ray install its third-party requirements there. (A caller who initialises Ray passes
    ``runtime_env=StagedPackage().runtime_env()`` to ``ray.init`` for the same.) A task whose worker or
    node dies is run again up to ``max_retries`` times (a trial is a pure function of its spec, so a
    rerun gives the same result); trials lost past that raise :class:`TrialsLost` once every other
    trial has finished.
    """

    def __init__(
        self,
        address: str | None = None,
        num_cpus: int | None = None,
        trial_fn: TrialFunction = run_trial,
        *,
        install_dependencies: bool = False,
        max_retries: int = 3,
    ) -> None:
        try:
            import ray
        except ImportError as exc:  # pragma: no cover - ray is installed in the dev environment
            raise RuntimeError("the Ray backend needs ray: pip install 'rfgrasp-bt[ray]'") from exc
        from .raycluster import StagedPackage, require_token_auth, start_local

        require_token_auth()
        self._ray = ray
        self._started = False
        self._package: StagedPackage | None = None
        if not ray.is_initialized():
            if address:
                self._package = StagedPackage()
                env = self._package.runtime_env(install_dependencies)
                ray.init(address=address, runtime_env=env, log_to_driver=False)
            else:
                start_local(num_cpus)
            self._started = True
        self.trial_fn = trial_fn
        self._fresh: Any = ray.remote(num_cpus=1, max_retries=max_retries, max_calls=1)(run_captured)
        self._shared: Any = ray.remote(num_cpus=1, max_retries=max_retries)(run_captured)

    def run(self, specs: list[TrialSpec], out_dir: str, record: bool) -> Iterator[TrialResult]:
        ray = self._ray
        remote = self._fresh if _needs_fresh_process(specs) else self._shared
        pending = {remote.remote(self.trial_fn, spec.to_dict(), record): spec for spec in specs}
        lost: list[str] = []
        reason = ""
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    spec = pending.pop(ref)
                    try:
                        output = ray.get(ref)
                    except (
                        ray.exceptions.WorkerCrashedError,
                        ray.exceptions.NodeDiedError,
                        ray.exceptions.ObjectLostError,
                        ray.exceptions.OwnerDiedError,
                    ) as exc:
                        lost.append(spec.trial_id)
                        reason = type(exc).__name__
                        continue
                    yield deliver(output, out_dir)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
        if lost:
            raise TrialsLost(lost, reason)

    def close(self) -> None:
        if self._package is not None:
            self._package.close()
            self._package = None
        if self._started:
            self._ray.shutdown()
            self._started = False


def _needs_fresh_process(specs: list[TrialSpec]) -> bool:
    return any(spec.kind != "synthetic" for spec in specs)


def make_executor(
    backend: str,
    workers: int,
    ray_address: str | None = None,
    trial_fn: TrialFunction = run_trial,
    install_dependencies: bool = False,
) -> Executor:
    if backend == "local":
        return LocalExecutor(workers, trial_fn)
    if backend == "ray":
        return RayExecutor(
            ray_address,
            num_cpus=workers if not ray_address else None,
            trial_fn=trial_fn,
            install_dependencies=install_dependencies,
        )
    raise ValueError(f"unknown backend {backend!r} (local or ray)")
