"""Start-up time of the ``rfgrasp`` commands that only read trees (medians of fresh processes).

    .venv/bin/python benchmarks/bench_cli_startup.py [--repeats 7]

Each figure is the wall time of a new Python process running the console script's entry point
(``rfgrasp_bt.cli:main``) to completion on a shipped tree, so it includes the interpreter's own
start-up. ``import numpy`` alone (the floor: the port types need it) and ``import torch`` alone
are printed for comparison: before the heavy libraries were imported lazily, every command paid for
torch. The last line lists which heavy libraries each command
imported (none is expected for ``validate`` and ``show``). ``validate`` of an alias bomb (a 0.5 KiB
tree whose aliases expand to 9**9 nodes, refused with exit 2) shows that refusing it costs no more
than validating a normal tree.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "trees" / "prioritized_sorting.yaml"
HEAVY = ("torch", "rerun", "pybullet", "open3d", "casadi", "scipy")
ENTRY = (
    "import sys\nfrom rfgrasp_bt.cli import main\n"
    "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
    "print(','.join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)\n"
)


def _time(code: str, args: list[str]) -> tuple[float, str]:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT, check=False)
    return time.perf_counter() - start, done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    entry = ENTRY.format(heavy=HEAVY)
    bomb = Path(tempfile.mkdtemp()) / "bomb.yaml"
    lines = ["tree: bomb", "x0: &a0 [{fail_with: {}}]"]
    lines += [f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    bomb.write_text("\n".join([*lines, "root: {sequence: {memory: true, children: *a9}}", ""]))
    cases = {
        "rfgrasp validate": (entry, ["validate", str(TREE)]),
        "rfgrasp validate alias bomb": (entry, ["validate", str(bomb)]),
        "rfgrasp show": (entry, ["show", str(TREE)]),
        "rfgrasp --help": (entry, ["--help"]),
        "python -c 'import numpy'": ("import numpy", []),
        "python -c 'import torch'": ("import torch", []),
    }
    medians: dict[str, float] = {}
    imported: dict[str, str] = {}
    for name, (code, argv) in cases.items():
        runs = [_time(code, argv) for _ in range(args.repeats)]
        medians[name] = statistics.median(t for t, _ in runs)
        imported[name] = runs[-1][1]
    load = os.getloadavg()[0]
    print(f"start-up, median of {args.repeats} fresh processes ({TREE.relative_to(ROOT)}; load average {load:.1f}):")
    for name, value in medians.items():
        print(f"  {name:28s} {value:6.3f} s")
    ratio = medians["python -c 'import torch'"] / medians["rfgrasp validate"]
    print(f"  import torch / validate: {ratio:.1f}x")
    for name in ("rfgrasp validate", "rfgrasp show"):
        print(f"  heavy libraries imported by {name}: {imported[name] or 'none'}")


if __name__ == "__main__":
    main()
