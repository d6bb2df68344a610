"""The task trees, scenarios and grasp models shipped inside the package, found by name or repository path.

In the repository they live in ``trees/``, ``sim/scenarios/`` and ``rfgrasp_bt/models/``; installed, they
are the package data of ``rfgrasp_bt.trees``, ``rfgrasp_bt.sim.scenarios`` and ``rfgrasp_bt``. Both
layouts are found through :mod:`importlib.resources`, so an editable install, a wheel and a Ray worker's
copy resolve a name the same way, from any working directory. A bundled file is written portably as its
repository path (``trees/single_target.yaml``): suites, trees and trial ids name it so, and every
machine maps that back to its own installed copy.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

from .errors import InputError, Problem

__all__ = ["Kind", "folder", "names", "find", "resolve", "argument", "portable", "locate"]

Kind = Literal["tree", "scenario"]

#: repository prefix -> (package, folder inside it) of each bundle
_BUNDLES: dict[str, tuple[str, str]] = {
    "trees": ("rfgrasp_bt.trees", ""),
    "sim/scenarios": ("rfgrasp_bt.sim.scenarios", ""),
    "rfgrasp_bt/models": ("rfgrasp_bt", "models"),
}
_PREFIX: dict[str, str] = {"tree": "trees", "scenario": "sim/scenarios"}


def folder(prefix: str) -> Path:
    """Where the bundle written as ``prefix`` (``trees``, ``sim/scenarios``, ``rfgrasp_bt/models``) is here."""
    package, sub = _BUNDLES[prefix]
    return Path(str(resources.files(package))) / sub


def names(kind: Kind) -> list[str]:
    """The bundled trees or scenarios by name (``lib/`` subtrees are not tasks and are left out)."""
    return sorted(p.stem for p in folder(_PREFIX[kind]).glob("*.yaml"))


def find(text: str, kind: Kind) -> Path | None:
    """A bundled file named by ``text``: a bare name (``single_target``) or a repository path
    (``trees/single_target.yaml``, ``sim/scenarios/soft_cover.yaml``); None when there is none."""
    written = Path(text)
    if not written.is_absolute() and len(written.parts) == 1 and written.suffix == "":
        candidate = folder(_PREFIX[kind]) / f"{text}.yaml"
        return candidate if candidate.is_file() else None
    posix = written.as_posix()
    for prefix in _BUNDLES:
        if posix.startswith(prefix + "/"):
            candidate = folder(prefix) / posix[len(prefix) + 1 :]
            return candidate if candidate.is_file() else None
    return None


def resolve(text: str, kind: Kind, bases: tuple[Path, ...] = ()) -> Path | None:
    """``text`` as a file: absolute, else relative to each of ``bases`` in turn, else a bundled one."""
    written = Path(text)
    if written.is_absolute():
        return written if written.is_file() else None
    for base in bases:
        if (base / written).is_file():
            return base / written
    return find(text, kind)


def argument(value: str | Path, kind: Kind) -> Path:
    """A command-line TREE: an existing file, else a bundled name or repository path.

    Raises :class:`InputError` listing the bundled names when it is neither.
    """
    found = resolve(str(value), kind, (Path.cwd(),))
    if found is None:
        choices = ", ".join(names(kind))
        raise InputError(Problem(str(value), 1, 1, f"cannot read file: no such file, nor a bundled {kind} ({choices})"))
    return found


def portable(path: Path) -> str:
    """A bundled file as its repository path, any other file as its absolute path."""
    resolved = path.resolve()
    for prefix in _BUNDLES:
        try:
            return f"{prefix}/{resolved.relative_to(folder(prefix).resolve()).as_posix()}"
        except ValueError:
            continue
    return str(resolved)


def locate(text: str) -> Path:
    """The inverse of :func:`portable`, on whichever machine runs the trial."""
    posix = Path(text).as_posix()
    for prefix in _BUNDLES:
        if posix.startswith(prefix + "/"):
            return folder(prefix) / posix[len(prefix) + 1 :]
    return Path(text)
