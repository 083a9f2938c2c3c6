"""The profile's controller, ready to run: design, constants, reference rows and state.

The campaign runner owns one :class:`Controller` and hands it to the bench backend for
each cycle; the backend calls the compiled step with its arrays. Everything the
controller carries from one cycle to the next (its state, and the learnt feed-forward
when learning is on) is in :meth:`snapshot`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..plant.params import BenchParams
from ..references.cycle import CycleReference, build_cycle, in_contact_parts, load_cycles_of
from .config import ControlConfig
from .design import ControllerDesign, design_controller
from .force_reference import ForceStateReference, force_state_reference
from .layout import STATE, C, R
from .learning import learn
from .pack import controller_constants, history_segment, reference_rows
from .step import new_state


class Controller:
    """The hybrid controller of ``config``, designed on the nominal bench ``bench`` (the
    bench the profile states: the controller knows the bench only by its card)."""

    def __init__(self, config: ControlConfig, bench: BenchParams):
        self.config = config
        self.bench = bench
        self.design: ControllerDesign = design_controller(config, self.bench)
        #: a test in contact: its first, between and last cycles' references and rows
        self.parts = [self._part(ref) for ref in in_contact_parts(config.cycle, bench)
                      ] if config.cycle.in_contact_cycles else []  # fmt: skip
        if self.parts:
            self.reference, self.force_reference, self.refs = self.parts[0]
        else:
            self.reference: CycleReference = build_cycle(config.cycle, self.bench)
            self.force_reference: ForceStateReference = force_state_reference(
                self.bench, self.reference
            )
            self.refs = reference_rows(self.reference, self.force_reference, self.design)
        #: the constants and the nominal model the step reads
        self.c = controller_constants(config, self.bench, self.design)
        self.p_nom = self.bench.to_array()
        self.st = new_state()
        self.learns = config.law.learning.enabled
        f = config.law.force
        #: the load loop takes the stiffness each cycle measured (control.force.follow_stiffness)
        self.follows = f.follow_stiffness and f.feedback == "load-cell"
        w = config.cycle.force.waveform
        #: a variable-amplitude history, whose next turning points each approach runs
        self.history = w.history if w is not None else None

    def _part(self, ref: CycleReference) -> tuple:
        """A window of a test in contact: its reference, no Eq. 6-8 trajectory (its load
        loop follows none, and a segment of hours would take minutes to integrate: NaN in
        the traces, 0 in the rows), its rows."""
        fsr = ForceStateReference(*(np.full(ref.n, np.nan) for _ in range(3)))
        rows = reference_rows(ref, fsr, self.design)
        rows[:, [R.p_pd, R.p_nd, R.u_d]] = 0.0
        return ref, fsr, rows

    def prepare(self, n: int) -> None:
        """Before cycle ``n``: in contact, the part of the test it is (the landing, a
        segment between, the release); a history's turning points for its approach, in
        the constants the step reads and in the reference's load cycles (the targets it
        is measured on)."""
        if self.parts:
            last = self.config.cycle.in_contact_cycles
            part = self.parts[0 if n == 1 else 2 if n >= last else 1]
            self.reference, self.force_reference, self.refs = part
        if self.history is None:
            return
        history_segment(self.c, self.history, n - 1)
        cycles = load_cycles_of(self.config.cycle.force, n - 1)
        self.reference = replace(self.reference, cycles=cycles)

    # --- what carries over from cycle to cycle ----------------------------------
    @property
    def snapshot_size(self) -> int:
        return STATE.size + (self.reference.n if self.learns else 0) + int(self.follows)

    def snapshot(self) -> np.ndarray:
        """The state, then the learnt feed-forward when learning is on, then the stiffness
        the load loop follows when it follows one."""
        parts = [self.st] + ([self.refs[:, R.u_ff]] if self.learns else [])
        parts += [np.array([self.c[C.l_ks]])] if self.follows else []
        return np.concatenate(parts)

    def restore(self, snap: np.ndarray) -> None:
        snap = np.asarray(snap, dtype=float)
        self.st = snap[: STATE.size].copy()
        end = STATE.size + (self.reference.n if self.learns else 0)
        if self.learns:
            self.refs[:, R.u_ff] = snap[STATE.size : end]
        if self.follows:
            self.c[C.l_ks] = snap[end]

    def follow_stiffness(self, measured_n_m: float) -> None:
        """After a cycle: the stiffness its load-displacement slope measured becomes the
        one the load law divides a ramp's rate by (within a tenth and ten times the card's;
        a cycle that measured none leaves it)."""
        if not self.follows or not np.isfinite(measured_n_m) or measured_n_m <= 0:
            return
        card = self.bench.structure_stiffness_n_m
        self.c[C.l_ks] = min(max(measured_n_m, 0.1 * card), 10.0 * card)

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
