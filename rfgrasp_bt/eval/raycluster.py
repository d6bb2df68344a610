"""Ray as this project uses it: token authentication always on, loopback where Ray allows it, and the
package shipped to every node with each sweep.

Ray runs whatever code it is sent, so a cluster without authentication hands code execution to anyone
who can reach it. :func:`require_token_auth` makes every Ray process this driver starts or joins use
token authentication (``RAY_AUTH_MODE=token``; the token comes from ``RAY_AUTH_TOKEN``,
``RAY_AUTH_TOKEN_PATH`` or ``~/.ray/auth_token``, generated there for a new local cluster).

:func:`package_runtime_env` stages the installed ``rfgrasp_bt`` (code, trees, scenarios, grasp models;
editable or not) into one folder and ships it as Ray ``py_modules``, so the nodes need no copy of
rfgrasp-bt: only Python 3.11, ray and the third-party dependencies, which ``dependencies=True`` asks
Ray to install too (its ``pip`` runtime environment: slow the first time on each node, then cached).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from importlib import metadata, resources
from pathlib import Path
from typing import Any

__all__ = [
    "AUTH_MODE_VARIABLE",
    "LOOPBACK",
    "TORCH_CPU_INDEX",
    "require_token_auth",
    "start_local",
    "StagedPackage",
    "core_requirements",
]

AUTH_MODE_VARIABLE = "RAY_AUTH_MODE"
#: The node address of a local cluster. Ray replaces 127.0.0.1 (and ``localhost``) with the host's
#: address, and then binds its agents there; Linux routes all of 127.0.0.0/8 to the loopback interface,
#: and Ray keeps 127.0.0.2 as given. Elsewhere (macOS configures only 127.0.0.1) Ray uses loopback anyway.
LOOPBACK = "127.0.0.2" if sys.platform == "linux" else "127.0.0.1"
#: PyTorch's CPU-only wheels (the default Linux torch wheel pulls the CUDA runtime)
TORCH_CPU_INDEX = "https://download.pytorch.org/whl/cpu"
#: Sub-packages that pyproject maps from folders outside ``rfgrasp_bt/`` (``package-dir``)
_MAPPED_SUBPACKAGES = ("skills", "sim", "trees")
_SKIPPED = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")


def require_token_auth() -> None:
    """Turn token authentication on for this process and the Ray processes it starts.

    Raises ``RuntimeError`` when ``RAY_AUTH_MODE`` asks for anything else: this project never runs Ray
    without authentication. Call it before ``ray.init`` or ``ray.cluster_utils.Cluster``.
    """
    mode = os.environ.get(AUTH_MODE_VARIABLE, "token")
    if mode.lower() != "token":
        raise RuntimeError(
            f"{AUTH_MODE_VARIABLE}={mode}: rfgrasp-bt runs Ray only with token authentication "
            f"(unset it or set {AUTH_MODE_VARIABLE}=token)"
        )
    os.environ[AUTH_MODE_VARIABLE] = "token"
    from ray._raylet import AuthenticationMode, Config, get_authentication_mode

    if get_authentication_mode() != AuthenticationMode.TOKEN:
        Config.initialize("")  # ray was imported before the variable was set: re-read it


def start_local(num_cpus: int | None) -> None:
    """A single-node cluster on this machine: no dashboard, the node's address on loopback (:data:`LOOPBACK`).

    Ray 2.60's own gRPC servers (GCS, raylet, object manager, workers) still listen on every interface
    whatever the node's address; token authentication guards them (docs/evaluation.md lists what listens).
    """
    import ray

    require_token_auth()
    ray.init(
        address="local",
        num_cpus=num_cpus,
        include_dashboard=False,
        dashboard_host="127.0.0.1",
        _node_ip_address=LOOPBACK,
        log_to_driver=False,
    )


def core_requirements() -> list[str]:
    """rfgrasp-bt's run-time requirements (no extras), from the installed distribution's metadata."""
    from packaging.requirements import Requirement  # a dependency of ray

    requirements = [Requirement(text) for text in metadata.requires("rfgrasp-bt") or []]
    return [str(r) for r in requirements if r.marker is None or "extra" not in str(r.marker)]


class StagedPackage:
    """The installed ``rfgrasp_bt`` copied into one folder (``py_modules``), removed by :meth:`close`.

    An editable install keeps ``skills/``, ``sim/`` and ``trees/`` outside ``rfgrasp_bt/``; the staged
    copy has the installed layout, so a node imports exactly what a wheel would hold.
    """

    def __init__(self) -> None:
        self._folder = Path(tempfile.mkdtemp(prefix="rfgrasp-bt-ray-"))
        self.path = self._folder / "rfgrasp_bt"
        source = Path(str(resources.files("rfgrasp_bt")))
        shutil.copytree(source, self.path, ignore=_SKIPPED)
        for name in _MAPPED_SUBPACKAGES:
            sub = Path(str(resources.files(f"rfgrasp_bt.{name}")))
            if sub.resolve() != (source / name).resolve():
                shutil.copytree(sub, self.path / name, ignore=_SKIPPED, dirs_exist_ok=True)

    def runtime_env(self, dependencies: bool = False) -> dict[str, Any]:
        """The Ray runtime environment of each trial: this package and, optionally, its dependencies
        installed by Ray's ``pip`` (torch from the CPU-only index)."""
        env: dict[str, Any] = {"py_modules": [str(self.path)]}
        if dependencies:
            env["pip"] = {
                "packages": core_requirements(),
                "pip_install_options": ["--extra-index-url", TORCH_CPU_INDEX, "--disable-pip-version-check"],
            }
        return env

    def close(self) -> None:
        shutil.rmtree(self._folder, ignore_errors=True)
