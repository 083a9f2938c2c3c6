"""What a campaign carries from one cycle to the next, besides the controller and the bench.

:class:`CampaignState` is the runner's (the worst cycle so far, the failing count, how
the test ended) with the loop's own (:class:`LoopState`: the reference stiffness, the
rainflow count). It is an array only at the journal's boundary, in the :data:`HEAD`
layout, whose signature is sealed in every run's manifest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from ..fatigue.counting import RESIDUE_MAX
from ..spec.layout import Field, Layout


class EndCode(IntEnum):
    """Whether the test goes on, and if not, what ended it."""

    RUNNING = 0
    SPECIMEN_FAILURE = 1
    LIMIT_STOP = 2  # a limit whose action is stop
    RUNOUT = 3

    @property
    def how(self) -> str:
        """The word the summary and the manifest use."""
        return _HOW[self]


_HOW = {
    EndCode.RUNNING: "running",
    EndCode.SPECIMEN_FAILURE: "specimen-failure",
    EndCode.LIMIT_STOP: "limit-stop",
    EndCode.RUNOUT: "run-out",
}

HEAD = Layout(
    "journal_head",
    2,
    [
        Field(
            "worst_cycle", "the cycle with the worst value of campaign.worst_statistic (0: none)"
        ),
        Field("worst_value", "that value (NaN: none yet)"),
        Field("reference_stiffness", "stiffness measured in the reference cycle (N/mm)"),
        Field("failing_cycles", "cycles so far that break an acceptance limit"),
        Field(
            "end_code",
            "0 running on; 1 the specimen failed; 2 a limit with action stop; 3 a run-out",
        ),
        Field("miner_closed", "Miner's damage of the rainflow cycles closed so far"),
        Field("residue_count", "turning points in the rainflow residue"),
        Field("residue", "the rainflow residue's turning points (N), open cycles", RESIDUE_MAX),
    ],
)
_H = HEAD.index


@dataclass
class LoopState:
    """The cycle loop's accumulators across cycles."""

    #: the stiffness measured in the reference cycle (N/mm), NaN until then
    reference_stiffness: float = math.nan
    #: Miner's damage of the rainflow cycles closed so far
    miner_closed: float = 0.0
    #: the rainflow residue's turning points (N): the cycles still open
    residue: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class CampaignState:
    """The runner's state after a cycle (the loop's included)."""

    worst_cycle: int = 0
    worst_value: float = math.nan
    failing_cycles: int = 0
    end: EndCode = EndCode.RUNNING
    loop: LoopState = field(default_factory=LoopState)

    @property
    def running(self) -> bool:
        return self.end is EndCode.RUNNING

    def to_array(self) -> np.ndarray:
        """The journal's head."""
        h = np.zeros(HEAD.size)
        residue = np.asarray(self.loop.residue, float)
        if residue.size > RESIDUE_MAX:
            raise ValueError(f"a rainflow residue of {residue.size} points (at most {RESIDUE_MAX})")
        h[_H.worst_cycle] = self.worst_cycle
        h[_H.worst_value] = self.worst_value
        h[_H.reference_stiffness] = self.loop.reference_stiffness
        h[_H.failing_cycles] = self.failing_cycles
        h[_H.end_code] = int(self.end)
        h[_H.miner_closed] = self.loop.miner_closed
        h[_H.residue_count] = residue.size
        h[HEAD.slice("residue")][: residue.size] = residue
        return h

    @classmethod
    def from_array(cls, h: np.ndarray) -> CampaignState:
        h = np.asarray(h, float)
        if h.size != HEAD.size:
            raise ValueError(f"a journal head of {h.size} floats, the layout has {HEAD.size}")
        count = int(h[_H.residue_count])
        loop = LoopState(
            float(h[_H.reference_stiffness]),
            float(h[_H.miner_closed]),
            h[HEAD.slice("residue")][:count].copy(),
        )
        return cls(
            int(h[_H.worst_cycle]),
            float(h[_H.worst_value]),
            int(h[_H.failing_cycles]),
            EndCode(int(h[_H.end_code])),
            loop,
        )
