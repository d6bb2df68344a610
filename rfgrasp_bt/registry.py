"""The skill registry: one table of skills by name, as in Gymnasium's and ManiSkill's registries.

Skills arrive in two ways only: the project's own ``rfgrasp_bt.skills`` modules (registered with
:func:`register_skill` when imported) and third-party packages declaring an entry point in the
group ``rfgrasp_bt.skills`` whose value is a module or a Skill class. Nothing named in a tree file
is ever imported by name.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import pkgutil
from collections.abc import Iterator
from typing import TypeVar

from .inputcheck import did_you_mean
from .skill import Port, Skill

__all__ = [
    "ENTRY_POINT_GROUP",
    "RESERVED_PORT_NAMES",
    "RegistryError",
    "SkillRegistry",
    "REGISTRY",
    "register_skill",
    "default_registry",
]

ENTRY_POINT_GROUP = "rfgrasp_bt.skills"
#: keys every node of a tree file accepts, so no skill port may use them
RESERVED_PORT_NAMES = frozenset({"name"})

S = TypeVar("S", bound=type[Skill])


class RegistryError(Exception):
    """An unknown or duplicate skill name, or a broken plugin."""


class SkillRegistry:
    def __init__(self) -> None:
        self._skills: dict[str, type[Skill]] = {}
        self._origins: dict[str, str] = {}

    def register(self, cls: type[Skill], origin: str | None = None) -> type[Skill]:
        if not (isinstance(cls, type) and issubclass(cls, Skill)):
            raise RegistryError(f"{cls!r} is not a Skill subclass")
        name = cls.NAME
        if not name or not name.isidentifier():
            raise RegistryError(f"{cls.__qualname__}: NAME must be a snake_case identifier, got {name!r}")
        origin = origin or f"{cls.__module__}.{cls.__qualname__}"
        for port_name, port in cls.PORTS.items():
            if not isinstance(port, Port):
                raise RegistryError(f"{origin}: PORTS['{port_name}'] must be an InputPort(...) or OutputPort(...)")
            if port_name in RESERVED_PORT_NAMES or not port_name.isidentifier():
                raise RegistryError(f"{origin}: '{port_name}' cannot be a port name (reserved or not an identifier)")
        existing = self._skills.get(name)
        if existing is not None and existing is not cls:
            raise RegistryError(
                f"duplicate skill name '{name}': registered by {self._origins[name]}, again by {origin}"
            )
        self._skills[name] = cls
        self._origins[name] = origin
        return cls

    def get(self, name: str) -> type[Skill]:
        try:
            return self._skills[name]
        except KeyError:
            raise RegistryError(f"unknown skill '{name}'{self.suggest(name)}") from None

    def suggest(self, name: str, extra: list[str] | None = None) -> str:
        return did_you_mean(name, [*self._skills, *(extra or [])])

    def __contains__(self, name: object) -> bool:
        return name in self._skills

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._skills))

    def __len__(self) -> int:
        return len(self._skills)

    def names(self) -> list[str]:
        return sorted(self._skills)

    def origin(self, name: str) -> str:
        return self._origins[name]

    def load_entry_points(self, group: str = ENTRY_POINT_GROUP) -> None:
        """Register every skill a third-party package declares in the entry-point group."""
        for ep in importlib.metadata.entry_points(group=group):
            try:
                target = ep.load()
            except Exception as exc:  # a broken plugin must say which one it is
                raise RegistryError(f"entry point '{ep.name} = {ep.value}' failed to load: {exc}") from exc
            origin = f"entry point '{ep.name}' ({ep.value})"
            if isinstance(target, type):
                self.register(target, origin)
            else:
                for obj in vars(target).values():
                    is_skill = isinstance(obj, type) and issubclass(obj, Skill) and bool(obj.NAME)
                    if is_skill and obj.__module__ == target.__name__:
                        self.register(obj, origin)


#: The registry the project's own skills register into when ``rfgrasp_bt.skills`` is imported.
REGISTRY = SkillRegistry()


def register_skill(cls: S) -> S:
    """Class decorator: add a skill to the project registry."""
    REGISTRY.register(cls)
    return cls


_loaded = False


def default_registry() -> SkillRegistry:
    """The project registry with every built-in skill module imported and every plugin loaded."""
    global _loaded
    if not _loaded:
        import rfgrasp_bt.skills as builtin

        for module in pkgutil.iter_modules(builtin.__path__):
            module_name = f"{builtin.__name__}.{module.name}"
            try:
                importlib.import_module(module_name)
            except RegistryError:
                raise
            except Exception as exc:  # a broken skill module must say which one it is
                raise RegistryError(
                    f"skill module {module_name} failed to import: {type(exc).__name__}: {exc}"
                ) from exc
        REGISTRY.load_entry_points()
        _loaded = True
    return REGISTRY
