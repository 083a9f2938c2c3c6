"""What the references of a cycle are made from: the moves, the force profile, the switch
and the control period (built from a profile by ``campaign/assembly.py``)."""

from __future__ import annotations

from dataclasses import dataclass

from ..profile.schema import ForceReference, PositionReference, Switching


@dataclass(frozen=True)
class CycleConfig:
    position: PositionReference
    force: ForceReference
    switch: Switching
    #: the control period (s): the references are sampled at it
    dt: float
    #: a test that stays in contact: its planned cycles (segments); 0: every cycle lands
    in_contact_cycles: int = 0

    def with_switch(self, **changes) -> CycleConfig:
        """The same cycle with other switch settings (a trial threshold, say)."""
        switch = self.switch.model_copy(update=changes)
        return CycleConfig(self.position, self.force, switch, self.dt, self.in_contact_cycles)
