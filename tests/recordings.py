"""Reading an .rrd back (rerun 0.41's chunk reader), for tests that check what a recording shows."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rerun.chunk import RrdReader


@dataclass
class Entity:
    """Everything logged to one entity path: component columns, and (tick, values) rows per component."""

    static: dict[str, Any] = field(default_factory=dict)
    rows: dict[str, list[tuple[int | None, Any]]] = field(default_factory=dict)

    @property
    def components(self) -> set[str]:
        return set(self.static) | set(self.rows)

    def values(self, component: str) -> list[Any]:
        """The component's values in tick order (static first)."""
        rows = sorted(self.rows.get(component, []), key=lambda r: -1 if r[0] is None else r[0])
        return ([self.static[component]] if component in self.static else []) + [v for _, v in rows]

    def last(self, component: str) -> Any:
        return self.values(component)[-1]

    def ticks(self, component: str) -> list[int]:
        return sorted(t for t, _ in self.rows.get(component, []) if t is not None)


def read_recording(path: Path) -> dict[str, Entity]:
    """Entity path (without the leading ``/``) -> :class:`Entity`."""
    entities: dict[str, Entity] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        entity = entities.setdefault(chunk.entity_path.lstrip("/"), Entity())
        ticks = batch.column("tick").to_pylist() if "tick" in batch.schema.names else [None] * batch.num_rows
        for name in batch.schema.names:
            if ":" not in name:
                continue
            for tick, value in zip(ticks, batch.column(name).to_pylist(), strict=True):
                if value is None:
                    continue
                if chunk.is_static:
                    entity.static[name] = value
                else:
                    entity.rows.setdefault(name, []).append((tick, value))
    return entities
