"""Before/after figures from one run: the same measurements on the working tree and on an older commit.

A benchmark given ``--baseline-ref REF`` exports ``REF`` with ``git archive`` into a temporary folder
(``skills/`` and ``sim/`` linked in as ``rfgrasp_bt.skills`` and ``rfgrasp_bt.sim``, the package-dir
mapping of pyproject), then starts two worker processes running the *same* benchmark script: one
importing the working tree's package, one importing the export (``PYTHONPATH`` comes before the
editable install). Each measurement unit (a plain function of the script, JSON in and out) runs in
both workers in turn, alternating which goes first, so both see the same load on a shared machine and
every figure can be printed with its ratio to the baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, closing, contextmanager
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
_WORKER_FLAG = "--baseline-worker"
_RESULT_FD = "RFGRASP_BENCH_RESULT_FD"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--baseline-ref",
        metavar="REF",
        help="also measure git commit REF in the same run (interleaved) and print each figure's ratio to it",
    )
    parser.add_argument(_WORKER_FLAG, action="store_true", help=argparse.SUPPRESS)


def serve(units: dict[str, Callable[..., Any]]) -> None:
    """Worker side: run ``{"unit": name, "args": [...]}`` requests from stdin, answer on the result pipe.

    Results go to their own file descriptor: solvers print to stdout from C++.
    """
    import rfgrasp_bt

    with os.fdopen(int(os.environ[_RESULT_FD]), "w") as out:
        out.write(json.dumps({"package": str(Path(rfgrasp_bt.__file__).parent)}) + "\n")
        out.flush()
        for line in sys.stdin:
            request = json.loads(line)
            out.write(json.dumps(units[request["unit"]](*request["args"])) + "\n")
            out.flush()


class Worker:
    """One benchmark process importing the package from ``package_root`` (None: the working tree)."""

    def __init__(self, script: Path, package_root: Path | None, extra_args: Sequence[str] = ()) -> None:
        env = dict(os.environ)
        if package_root is not None:
            env["PYTHONPATH"] = os.pathsep.join([str(package_root), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        read_fd, write_fd = os.pipe()
        env[_RESULT_FD] = str(write_fd)
        self.process = subprocess.Popen(
            [sys.executable, str(script), _WORKER_FLAG, *extra_args],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            env=env,
            pass_fds=(write_fd,),
            text=True,
        )
        os.close(write_fd)
        self.results = os.fdopen(read_fd)
        self.package = self._read()["package"]

    def _read(self) -> Any:
        line = self.results.readline()
        if not line:
            raise RuntimeError(f"benchmark worker exited with status {self.process.wait()}")
        return json.loads(line)

    def run(self, unit: str, *args: Any) -> Any:
        assert self.process.stdin is not None
        self.process.stdin.write(json.dumps({"unit": unit, "args": list(args)}) + "\n")
        self.process.stdin.flush()
        return self._read()

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()
        self.results.close()


@contextmanager
def exported(ref: str) -> Iterator[Path]:
    """The tree of commit ``ref`` in a temporary folder, importable as ``rfgrasp_bt``."""
    with tempfile.TemporaryDirectory(prefix="rfgrasp-baseline-") as folder:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True, capture_output=True).stdout
        archive_path = Path(folder) / "tree.tar"
        archive_path.write_bytes(archive)
        root = Path(folder) / "tree"
        with tarfile.open(archive_path) as tar:
            tar.extractall(root, filter="data")
        for name in ("skills", "sim"):
            (root / "rfgrasp_bt" / name).symlink_to(root / name, target_is_directory=True)
        yield root


class Comparison:
    """Runs units on the working tree, and on a baseline commit when one is given, alternately."""

    def __init__(self, script: str, baseline_ref: str | None, extra_args: Sequence[str] = ()) -> None:
        self._script = Path(script).resolve()
        self._ref = baseline_ref
        self._extra = list(extra_args)
        self._stack = ExitStack()
        self.workers: dict[str, Worker] = {}
        self._runs = 0

    def __enter__(self) -> Comparison:
        with ExitStack() as stack:
            self.workers["now"] = stack.enter_context(closing(Worker(self._script, None, self._extra)))
            if self._ref:
                root = stack.enter_context(exported(self._ref))
                base = self.workers["base"] = stack.enter_context(closing(Worker(self._script, root, self._extra)))
                if Path(base.package).resolve() != (root / "rfgrasp_bt").resolve():
                    raise RuntimeError(f"the baseline worker imported {base.package}, not the export")
            self._stack = stack.pop_all()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def run(self, unit: str, *args: Any) -> dict[str, Any]:
        """``{"now": result, "base": result}`` (no ``"base"`` without a baseline)."""
        names = list(self.workers)
        if self._runs % 2:
            names.reverse()
        self._runs += 1
        return {name: self.workers[name].run(unit, *args) for name in names}


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 0) -> tuple[float, float]:
    """Median wall-clock and process-CPU seconds of ``repeats`` calls after ``warmup`` calls.

    On a machine shared by busy teammates, wall time includes waiting for a core; the CPU time of
    this process is the steadier figure of what the code itself costs.
    """
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start_wall)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def ratio(now: float, base: float | None) -> str:
    """``" (0.42x)"``: the figure as a fraction of the baseline's, or nothing without one."""
    if base is None:
        return ""
    return f" ({now / base:.2f}x)" if base else " (  n/a)"
