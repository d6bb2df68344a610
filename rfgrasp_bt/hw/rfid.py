"""The RFID reader of a cell: an LLRP reader's read windows as a :class:`~rfgrasp_bt.interfaces.RFIDReader`.

Each :meth:`~LLRPRFIDReader.inventory` and :meth:`~LLRPRFIDReader.locate` call runs one read window
(``rfid.read_window`` of the cell file) and blocks for it: a skill's localisation round is that
long on hardware. The product attributes of each tag come from the cell file's ``rfid.tags`` (the
deployment's inventory database), keyed by the name trees use; a tag's ``epc`` attribute is the
EPC-96 (hex) the reader reports, which defaults to the name itself. A tag the file does not list is
reported by its EPC with no attributes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rfgrasp_bt.interfaces import TagEstimate, TagInfo

from .cell import CellConfig
from .llrp import LLRPReader, TagRead
from .rf_localization import PhaseLocalizer

__all__ = ["LLRPRFIDReader"]

#: The localiser's search box around the workspace (m): a tag may sit below the table top in a bin.
_MARGIN = np.array([0.3, 0.3, 0.3])


class LLRPRFIDReader:
    """Inventory and localisation over an :class:`~rfgrasp_bt.hw.llrp.LLRPReader`."""

    def __init__(self, reader: LLRPReader, cell: CellConfig, clock: Callable[[], float]) -> None:
        self._reader = reader
        self._cell = cell
        self._clock = clock
        bounds = (cell.workspace_low - _MARGIN, cell.workspace_high + _MARGIN)
        self._localizer = PhaseLocalizer(cell.rfid, bounds)
        self._tags = cell.rfid.tags
        self._epcs = {name: str(attributes.get("epc", name)).lower() for name, attributes in self._tags.items()}
        self._names = {epc: name for name, epc in self._epcs.items()}
        #: the last window's reads (the dry run logs them)
        self.last_reads: list[TagRead] = []

    def _window(self) -> list[TagRead]:
        self.last_reads = self._reader.read(self._cell.rfid.read_window)
        return self.last_reads

    def inventory(self) -> list[TagInfo]:
        names = sorted({self._names.get(read.epc, read.epc) for read in self._window()})
        return [TagInfo(epc=name, attributes=dict(self._tags.get(name, {}))) for name in names]

    def locate(self, epc: str) -> TagEstimate | None:
        estimate = self._localizer.locate(self._epcs.get(epc, epc), self._window(), time=self._clock())
        return (
            None
            if estimate is None
            else TagEstimate(epc, estimate.position, estimate.covariance, estimate.time, estimate.antennas_used)
        )

    def close(self) -> None:
        self._reader.close()
