"""A sweep on a real two-node Ray cluster on this machine (loopback, token authentication), losing a node
midway: every trial still comes back, identical to the local backend's, run from the shipped package."""

from __future__ import annotations

import json
import secrets
import sys
import threading
import time
from pathlib import Path

import pytest

from rfgrasp_bt.eval import LocalExecutor, RayExecutor, ResultStore, load_suite, run_suite, run_trial

SUITE = """\
suite: cluster
seeds: 2
systems:
  rfgrasp: {label: RF-Grasp, kind: synthetic, parameters: {delay: 3.0}}
  baseline: {label: Baseline, kind: synthetic, parameters: {delay: 3.0}}
scenarios:
  - {name: M1N1, generate: {occlusions: 1, distractors: 1}}
"""


def marked_trial(spec: dict, out_dir: str, record: bool):
    """``run_trial``, leaving a note of where it started (node, the rfgrasp_bt it imported, auth mode)."""
    import ray
    from ray._private.authentication.authentication_utils import is_token_auth_enabled

    import rfgrasp_bt

    note = {
        "trial": spec["system"] + "/" + str(spec["seed"]),
        "node": ray.get_runtime_context().get_node_id() if ray.is_initialized() else "local",
        "package": rfgrasp_bt.__file__,
        "token_auth": is_token_auth_enabled(),
    }
    notes = Path(spec["parameters"]["notes"])
    name = secrets.token_hex(6)
    (notes / f"{name}.tmp").write_text(json.dumps(note))
    (notes / f"{name}.tmp").rename(notes / f"{name}.json")
    return run_trial(spec, out_dir, record)


def outcomes(path: Path) -> dict[str, dict]:
    return {trial_id: r.outcome() for trial_id, r in ResultStore(path).results().items()}


@pytest.mark.xdist_group("ray")  # one Ray cluster at a time on the machine, under pytest-xdist
def test_a_sweep_survives_losing_a_node_and_matches_the_local_backend(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ray
    import ray.cloudpickle
    from ray._raylet import AuthenticationTokenLoader
    from ray.cluster_utils import Cluster

    from rfgrasp_bt.eval.raycluster import LOOPBACK, StagedPackage, require_token_auth

    notes = tmp_path / "notes"
    notes.mkdir()
    suite_path = tmp_path / "suite.yaml"
    suite_path.write_text(SUITE.replace("delay: 3.0}", f"delay: 3.0, notes: '{notes}'}}"), encoding="utf-8")
    suite = load_suite(suite_path)
    local = run_suite(suite, tmp_path / "local", LocalExecutor(2, marked_trial), progress=False)
    for note in notes.iterdir():
        note.unlink()

    monkeypatch.chdir(tmp_path)  # Ray puts the driver's folder on the workers' path: not the checkout
    monkeypatch.setenv("RAY_AUTH_MODE", "token")
    monkeypatch.setenv("RAY_AUTH_TOKEN", secrets.token_hex(16))
    require_token_auth()
    AuthenticationTokenLoader.instance().reset_cache()  # an earlier test's cluster left its token cached
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the nodes cannot import tests/
    node_args = {"num_cpus": 1, "include_dashboard": False, "node_ip_address": LOOPBACK}
    cluster = Cluster(initialize_head=True, head_node_args=node_args)
    worker = cluster.add_node(**node_args)
    killed: list[str] = []

    def kill_the_worker_node_once_a_trial_runs_there() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if any(json.loads(n.read_text())["node"] == worker.node_id for n in notes.glob("*.json")):
                cluster.remove_node(worker, allow_graceful=False)
                killed.append(worker.node_id)
                return
            time.sleep(0.1)

    killer = threading.Thread(target=kill_the_worker_node_once_a_trial_runs_there)
    package = StagedPackage()  # what RayExecutor(address) ships: py_modules
    try:
        ray.init(
            address=cluster.address, _node_ip_address=LOOPBACK, runtime_env=package.runtime_env(), log_to_driver=False
        )
        executor = RayExecutor(trial_fn=marked_trial)
        killer.start()
        on_cluster = run_suite(suite, tmp_path / "cluster", executor, progress=False)
        killer.join()
    finally:
        ray.shutdown()
        cluster.shutdown()
        package.close()
        ray.cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
        monkeypatch.undo()
        AuthenticationTokenLoader.instance().reset_cache()

    assert killed == [worker.node_id]
    assert on_cluster.ran == local.ran == 4
    assert outcomes(on_cluster.results_path) == outcomes(local.results_path)
    started = [json.loads(n.read_text()) for n in notes.glob("*.json")]
    # The trial that was running on the lost node ran again, on the head node.
    on_lost_node = {n["trial"] for n in started if n["node"] == worker.node_id}
    assert on_lost_node and all(
        any(n["trial"] == t and n["node"] != worker.node_id for n in started) for t in on_lost_node
    )
    # Every trial ran the package the driver shipped (py_modules), not the checkout, with token auth.
    assert all("runtime_resources" in n["package"] and n["token_auth"] for n in started)
    # Logs come back to the driver's output folder.
    assert len(list((tmp_path / "cluster" / "logs").glob("*.log"))) == 4
