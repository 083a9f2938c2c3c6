"""What the controller is made from: its own settings, the cycle it follows, and whether
the bench has a load cell (built from a profile by ``campaign/assembly.py``)."""

from __future__ import annotations

from dataclasses import dataclass

from ..profile.control_schema import Control
from ..references.config import CycleConfig


@dataclass(frozen=True)
class ControlConfig:
    #: the control law's settings (gains, bandwidths, observer, learning, the period)
    law: Control
    cycle: CycleConfig
    load_cell: bool

    @property
    def dt(self) -> float:
        return self.law.sample_period_s
