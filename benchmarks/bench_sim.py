"""Simulator timings on this machine (medians): camera frames, physics rate, scenario build, RF reads.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--repeats N]``. Prints one line per figure.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import pybullet as p

from rfgrasp_bt.sim import load_world
from rfgrasp_bt.sim.scenarios import generate


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    n = args.repeats
    scenario = generate(occlusions=5, distractors=15, seed=0, start="fixed")  # arm + 16 blocks + 5 occluders

    with load_world(scenario, seed=0) as world:
        print(f"camera frame 320x240 (wrist, TinyRenderer): {_median_ms(world.camera.capture, n):.1f} ms")
    with load_world(scenario, seed=0, camera_width=640, camera_height=480) as world:
        print(f"camera frame 640x480 (wrist, TinyRenderer): {_median_ms(world.camera.capture, n):.1f} ms")
        print(f"overhead frame 320x240: {_median_ms(lambda: world.render_overhead(320, 240), n):.1f} ms")

        blocks = sum(1 for b in world.bodies.values() if b.kind == "object")
        world.robot.command_joints(world.robot.joint_positions() + np.array([0.8, 0.3, -0.3, 0.5, 0.5, 1.0]))
        steps = 240
        start = time.perf_counter()
        for _ in range(steps):
            p.stepSimulation(physicsClientId=world.client)
        raw = steps / (time.perf_counter() - start)
        ticks = 20
        tick_ms = _median_ms(world.step, ticks)
        print(f"physics, arm + {blocks} blocks: {raw:.0f} stepSimulation/s at 240 Hz")
        print(f"control tick (12 physics steps + arm control + collision check): {tick_ms:.1f} ms")
        print(f"  = {1000 / tick_ms * world.control_period:.1f}x real time")

        epc = world.spec.targets[0]
        rf_ms = _median_ms(lambda: world.rfid.locate(epc), 5 * n)
        print(f"RF localisation per read (6 antennas, least squares): {rf_ms:.2f} ms")
        target = world.robot.tool_pose()
        print(f"IK per call (closed form): {_median_ms(lambda: world.robot.solve_ik(target), 5 * n):.2f} ms")

    def build(name: str | dict) -> None:
        load_world(name, seed=0).close()

    for name in ("single_target", "multi_pile", "soft_cover"):
        print(f"scenario build {name}: {_median_ms(lambda name=name: build(name), max(3, n // 3)):.0f} ms")
    print(
        f"scenario build grid M=5 N=15 (incl. generate): "
        f"{_median_ms(lambda: build(generate(5, 15, seed=1, start='fixed')), max(3, n // 3)):.0f} ms"
    )


if __name__ == "__main__":
    main()
