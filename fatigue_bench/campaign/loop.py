"""One cycle after another on a bench, measured the same way for every bench.

:class:`CycleLoop` is the core of a campaign without its files: the bench executes the
cycle under the controller, the loop measures it from the recorded signals, adds the
statistics across cycles (the stiffness against the reference cycle's) and those only
the bench knows, and applies learning. The :class:`~fatigue_bench.campaign.runner.CampaignRunner`
adds judging, traces and the journal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..control.controller import Controller
from ..control.layout import C
from ..control.record import REC
from ..measure.segments import part_of, segment_statistics
from ..measure.statistics import cycle_statistics, load_signal
from ..profile.schema import Profile
from ..spec.statistics import BY_ORIGIN
from . import assembly
from .backend import BenchBackend
from .state import LoopState


class CycleLoop:
    """``profile``'s controller on ``bench``: :meth:`run_cycle` gives each cycle's row."""

    def __init__(self, profile: Profile, bench: BenchBackend, controller: Controller | None = None):
        self.profile = profile
        self.bench = bench
        self.controller = controller or assembly.controller(profile)
        self.measuring = assembly.measuring(profile, bench.knows_truth)
        self.record = np.zeros((self.controller.reference.n, REC.size))
        #: the reference stiffness and Miner's damage of the closed rainflow cycles
        self.state = LoopState()
        #: the rainflow count of the load so far (its residue is the state's)
        self.rainflow = assembly.rainflow_counter(profile)
        self.sn_curve = assembly.sn_curve(profile)

    def run_cycle(self, n: int) -> dict:
        """Cycle ``n`` on the bench; its statistics, every column filled once (the record
        of the cycle stays in :attr:`record` until the next one)."""
        ctl = self.controller
        ctl.prepare(n)
        if ctl.history is not None:  # this approach's turning points
            self.measuring = replace(self.measuring, targets=ctl.reference.cycles)
        if self.record.shape[0] != ctl.reference.n:  # in contact: the part's length
            self.record = np.zeros((ctl.reference.n, REC.size))
        extras = self.bench.run_cycle(n, ctl, self.record)
        rec, ref = self.record, ctl.reference
        stats = cycle_statistics(rec, ref, self.measuring, load_cycles=not ctl.parts)
        stats["in_contact_part"] = 0.0
        if ctl.parts:
            part = part_of(n, self.profile.campaign.cycles)
            stats = segment_statistics(stats, rec, ref, self.measuring, self.profile.references
                                       .force, part, int(ctl.c[C.pf_cycles]))  # fmt: skip
        stats["cycle"] = n
        ref_cycle = self.profile.campaign.reference_cycle
        if n == ref_cycle:
            self.state.reference_stiffness = stats["stiffness_n_mm"]
        ref_k = self.state.reference_stiffness
        ratio = float("nan")
        if n >= ref_cycle and math.isfinite(ref_k) and ref_k > 0:
            ratio = stats["stiffness_n_mm"] / ref_k
        stats["stiffness_ratio"] = ratio
        stats["miner_damage"] = self._count(load_signal(rec, self.measuring, ref))
        unknown = set(extras) - set(BY_ORIGIN["bench"])
        if unknown:
            raise ValueError(f"the bench returned statistics it does not own: {sorted(unknown)}")
        for name in BY_ORIGIN["bench"]:
            stats[name] = float(extras.get(name, float("nan")))
        self.controller.learn_from(rec, REC.offset("u_feedback_v"), REC.offset("mode"))
        self.controller.follow_stiffness(stats["stiffness_n_mm"] * 1e3)
        return stats

    def _count(self, load: np.ndarray) -> float:
        """Count the cycle's load; Miner's damage so far (the residue as half cycles)."""
        closed = self.rainflow.add(load)
        if self.sn_curve is None:
            return float("nan")
        curve = self.sn_curve
        self.state.miner_closed += curve.damage_of(closed)
        return self.state.miner_closed + curve.damage_of(self.rainflow.residue_cycles(), 0.5)

    def loop_state(self) -> LoopState:
        """The loop's own state after the last cycle (a copy)."""
        s = self.state
        return LoopState(s.reference_stiffness, s.miner_closed, self.rainflow.residue.copy())

    def restore_state(self, state: LoopState) -> None:
        self.state = LoopState(state.reference_stiffness, state.miner_closed)
        self.rainflow.residue = np.asarray(state.residue, float).copy()

    def snapshot(self) -> LoopSnapshot:
        """Everything a next cycle depends on: the loop's, the controller's, the bench's."""
        return LoopSnapshot(self.loop_state(), self.controller.snapshot(), self.bench.snapshot())

    def restore(self, snap: LoopSnapshot) -> None:
        self.restore_state(snap.state)
        self.controller.restore(snap.controller)
        self.bench.restore(snap.bench)


@dataclass
class LoopSnapshot:
    state: LoopState
    controller: np.ndarray
    bench: np.ndarray
