"""The profile's controller, ready to run: design, constants, reference rows and state.

The campaign runner owns one :class:`Controller` and hands it to the bench backend for
each cycle; the backend calls the compiled step with its arrays. Everything the
controller carries from one cycle to the next (its state, and the learnt feed-forward
when learning is on) is in :meth:`snapshot`.
"""

from __future__ import annotations

import numpy as np

from ..plant.params import BenchParams
from ..references.cycle import CycleReference, build_cycle
from .config import ControlConfig
from .design import ControllerDesign, design_controller
from .force_reference import ForceStateReference, force_state_reference
from .layout import STATE, R
from .learning import learn
from .pack import controller_constants, reference_rows
from .step import new_state


class Controller:
    """The hybrid controller of ``config``, designed on the nominal bench ``bench`` (the
    bench the profile states: the controller knows the bench only by its card)."""

    def __init__(self, config: ControlConfig, bench: BenchParams):
        self.config = config
        self.bench = bench
        self.reference: CycleReference = build_cycle(config.cycle, self.bench)
        self.force_reference: ForceStateReference = force_state_reference(
            self.bench, self.reference
        )
        self.design: ControllerDesign = design_controller(config, self.bench)
        #: the constants, the reference rows and the nominal model the step reads
        self.c = controller_constants(config, self.bench, self.design)
        self.refs = reference_rows(self.reference, self.force_reference, self.design)
        self.p_nom = self.bench.to_array()
        self.st = new_state()
        self.learns = config.law.learning.enabled

    # --- what carries over from cycle to cycle ----------------------------------
    @property
    def snapshot_size(self) -> int:
        return STATE.size + (self.reference.n if self.learns else 0)

    def snapshot(self) -> np.ndarray:
        """The state, then the learnt feed-forward when learning is on."""
        parts = [self.st] + ([self.refs[:, R.u_ff]] if self.learns else [])
        return np.concatenate(parts)

    def restore(self, snap: np.ndarray) -> None:
        snap = np.asarray(snap, dtype=float)
        self.st = snap[: STATE.size].copy()
        if self.learns:
            self.refs[:, R.u_ff] = snap[STATE.size :]

    def learn_from(self, record: np.ndarray, u_feedback: int, mode: int) -> None:
        """After a cycle: move a share of its feedback into the feed-forward (learning)."""
        if not self.learns:
            return
        lc = self.config.law.learning
        self.refs[:, R.u_ff] = learn(
            self.refs[:, R.u_ff],
            record[:, u_feedback],
            record[:, mode],
            lc.gain,
            lc.filter_hz,
            self.reference.dt,
        )
