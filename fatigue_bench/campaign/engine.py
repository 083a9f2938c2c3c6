"""The simulated campaign: plant, sensors and controller prepared once, then cycle after cycle.

The plant and controller states carry over from one cycle to the next; the
sensor noise of cycle ``n`` is drawn from ``(seed, n)``. Everything a later
cycle depends on is in :meth:`SimulatedBench.snapshot`, so a campaign can stop
after any cycle and resume bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ..control.design import ControllerDesign, design_controller
from ..control.learning import learn
from ..control.pack import controller_constants, reference_rows
from ..control.step import R_UFF, new_state
from ..plant.params import P_KS, BenchParams
from ..plant.sensors import SensorParams, noise_stream
from ..plant.simulate import held_state
from ..profile.schema import Profile
from ..references.cycle import CycleReference, build_cycle
from .damage import next_damage, stiffness
from .kernel import N_REC, REC_FC, REC_MODE, REC_UFB, run_cycle, workspace
from .statistics import cycle_statistics


@dataclass
class CycleResult:
    cycle: int
    stats: dict
    record: np.ndarray  # (n, N_REC), a view into a reused buffer: copy to keep it


class SimulatedBench:
    """The default bench of a profile, simulated, under the profile's controller."""

    def __init__(self, profile: Profile):
        self.profile = profile
        self.bench = BenchParams.from_bench(profile.bench)
        self.sensors = SensorParams.from_profile(profile.bench.sensors)
        self.reference: CycleReference = build_cycle(profile, self.bench)
        self.design: ControllerDesign = design_controller(profile, self.bench)
        self._p = self.bench.to_array()
        self._pn = self.bench.to_array()  # the nominal model the controller was designed on
        self._s = self.sensors.to_array()
        self._c = controller_constants(profile, self.bench, self.design)
        self._refs = reference_rows(self.reference, self.design)
        self._w = workspace()
        self._rec = np.zeros((self.reference.n, N_REC))
        self.x = held_state(self.bench, profile.references.position.start_m)
        self.st = new_state()
        self.next_cycle = 1
        self.damage = 0.0  # of the specimen (stays 0 unless its damage law is enabled)
        s = profile.bench.structure
        self.ages = s.kind == "specimen" and s.damage.enabled
        self.learns = profile.control.learning.enabled

    def snapshot(self) -> np.ndarray:
        """Everything the next cycle depends on: ``[next_cycle, damage, x..., st...]``, then
        the learnt feed-forward when learning is on."""
        parts = [[float(self.next_cycle), self.damage], self.x, self.st]
        if self.learns:
            parts.append(self._refs[:, R_UFF])
        return np.concatenate(parts)

    def restore(self, snap: np.ndarray) -> None:
        snap = np.asarray(snap, dtype=float)
        nx = self.x.size
        self.next_cycle = int(snap[0])
        self._set_damage(float(snap[1]))
        self.x = snap[2 : 2 + nx].copy()
        self.st = snap[2 + nx : 2 + nx + self.st.size].copy()
        if self.learns:
            self._refs[:, R_UFF] = snap[2 + nx + self.st.size :]

    @property
    def snapshot_size(self) -> int:
        return 2 + self.x.size + self.st.size + (self.reference.n if self.learns else 0)

    def _set_damage(self, damage: float) -> None:
        self.damage = damage
        if self.ages:
            self._p[P_KS] = stiffness(self.bench.structure_stiffness_n_m, damage)

    def _age(self, rec: np.ndarray) -> None:
        """Accumulate the cycle's damage into the specimen (its stiffness for the next cycle)."""
        if not self.ages:
            return
        d = self.profile.bench.structure.damage
        force_phase = rec[:, REC_MODE] > 0.5
        peak = float(rec[force_phase, REC_FC].max()) if force_phase.any() else 0.0
        self._set_damage(
            next_damage(peak, self.damage, d.reference_force_n, d.reference_cycles, d.exponent)
        )

    def run_cycle(self) -> CycleResult:
        n = self.next_cycle
        ref = self.reference
        noise = noise_stream(self.profile.campaign.seed, n, ref.n)
        run_cycle(
            self.x,
            self.st,
            self._p,
            self._s,
            self._c,
            self._pn,
            self._refs,
            noise,
            ref.dt,
            self.profile.control.substeps,
            self._w,
            self._rec,
        )
        self.next_cycle += 1
        sens = self.profile.bench.sensors
        stats = cycle_statistics(
            n,
            self._rec,
            ref,
            self.bench.u_max_v,
            self.profile.references.force.plateau_n,
            sens.position_resolution_m,
            sens.load_cell,
        )
        self._age(self._rec)
        stats["damage"] = self.damage
        if self.learns:
            lc = self.profile.control.learning
            self._refs[:, R_UFF] = learn(
                self._refs[:, R_UFF],
                self._rec[:, REC_UFB],
                self._rec[:, REC_MODE],
                lc.gain,
                lc.filter_hz,
                ref.dt,
            )
        return CycleResult(n, stats, self._rec)

    def cycles(self, count: int) -> Iterator[CycleResult]:
        for _ in range(count):
            yield self.run_cycle()
