"""The simulated bench: the profile's plant and sensors, run by the compiled cycle kernel.

The plant state carries over from one cycle to the next; the sensor noise of cycle
``n`` is drawn from ``(seed, n)``. What a later cycle depends on besides the controller
(the plant's state and the specimen's damage) is in :meth:`SimulatedBench.snapshot`, so a
campaign can stop after any cycle and resume bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..campaign.backend import Bench
from ..control.controller import Controller
from ..control.record import K
from ..plant.params import N_STATE, P_KS, BenchParams
from ..plant.sensors import SensorParams, noise_stream
from ..plant.simulate import held_state
from ..plant.specimen import next_damage, stiffness
from ..profile.schema import Profile
from .aside import compile_aside
from .kernel import join_aside, run_cycle


class SimulatedBench(Bench):
    """The bench of a profile, simulated (the controller may be designed on another card)."""

    kind = "simulated"
    knows_truth = True

    def __init__(self, profile: Profile):
        self.profile = profile
        self.bench = BenchParams.from_bench(profile.bench)
        self.sensors = SensorParams.from_profile(profile.bench.sensors)
        self._p = self.bench.to_array()
        self._s = self.sensors.to_array()
        self.x = held_state(self.bench, profile.references.position.start_m)
        self.damage = 0.0  # of the specimen (stays 0 unless its damage law is enabled)
        s = profile.bench.structure
        self.ages = s.kind == "specimen" and s.damage.enabled

    def warm_up(self) -> None:
        """On an empty compile cache: the plant's step compiled on another core meanwhile
        (the first cycle waits for it)."""
        compile_aside()

    # --- what carries over ---------------------------------------------------------
    @property
    def snapshot_size(self) -> int:
        return 1 + N_STATE

    def snapshot(self) -> np.ndarray:
        """``[damage, x...]``."""
        return np.concatenate([[self.damage], self.x])

    def restore(self, snap: np.ndarray) -> None:
        snap = np.asarray(snap, dtype=float)
        self._set_damage(float(snap[0]))
        self.x = snap[1 : 1 + N_STATE].copy()

    def _set_damage(self, damage: float) -> None:
        self.damage = damage
        if self.ages:
            self._p[P_KS] = stiffness(self.bench.structure_stiffness_n_m, damage)

    def _age(self, rec: np.ndarray) -> None:
        """Accumulate the cycle's damage into the specimen (its stiffness for the next cycle)."""
        if not self.ages:
            return
        d = self.profile.bench.structure.damage
        force_phase = rec[:, K.mode] > 0.5
        peak = float(rec[force_phase, K.contact_force_n].max()) if force_phase.any() else 0.0
        self._set_damage(
            next_damage(peak, self.damage, d.reference_force_n, d.reference_cycles, d.exponent)
        )

    # --- a cycle -----------------------------------------------------------------
    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        ref = controller.reference
        noise = noise_stream(self.profile.campaign.seed, cycle, ref.n)
        args = (
            self.x,
            controller.st,
            self._p,
            self._s,
            controller.c,
            controller.p_nom,
            controller.refs,
            noise,
            ref.dt,
            self.profile.control.substeps,
            record,
        )
        # a first compile: the plant's step compiled aside (kernel.py)
        join_aside(controller.st, controller.c, controller.p_nom, controller.refs)
        run_cycle(*args)
        self._age(record)
        return {"damage": self.damage}
