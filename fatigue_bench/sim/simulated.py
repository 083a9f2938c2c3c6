"""The simulated bench: the profile's plant and sensors, run by the compiled cycle kernel.

The plant state carries over from one cycle to the next; the sensor noise of cycle
``n`` is drawn from ``(seed, n)``. What a later cycle depends on besides the controller
(the plant's state and the specimen's damage) is in :meth:`SimulatedBench.snapshot`, so a
campaign can stop after any cycle and resume bit for bit.
"""

from __future__ import annotations

import time

import numpy as np

from ..campaign import assembly
from ..campaign.backend import Bench
from ..control.controller import Controller
from ..control.record import K
from ..plant.params import N_STATE, P_KS
from ..plant.sensors import noise_generator
from ..plant.simulate import held_state
from ..plant.specimen import AgeingSpecimen
from ..profile.schema import Profile
from .aside import compile_aside
from .kernel import join_aside, run_cycle


class SimulatedBench(Bench):
    """The bench of a profile, simulated (the controller may be designed on another card)."""

    kind = "simulated"
    knows_truth = True

    def __init__(self, profile: Profile):
        self.profile = profile
        self.bench = assembly.plant_card(profile)
        self.sensors = assembly.plant_sensors(profile)
        self._p = self.bench.to_array()
        self._s = self.sensors.to_array()
        self.x = held_state(self.bench, profile.references.position.start_m)
        #: the specimen's damage (stays 0 unless its damage law is enabled)
        self.specimen = assembly.specimen(profile)

    def warm_up(self) -> None:
        """On an empty compile cache: the plant's step compiled on another core meanwhile
        (the first cycle waits for it)."""
        compile_aside()

    # --- what carries over ---------------------------------------------------------
    @property
    def snapshot_size(self) -> int:
        return AgeingSpecimen.SNAPSHOT_SIZE + N_STATE

    def snapshot(self) -> np.ndarray:
        """``[the specimen's (its damage, a contact in progress), x...]``."""
        return np.concatenate([self.specimen.snapshot(), self.x])

    def restore(self, snap: np.ndarray) -> None:
        snap = np.asarray(snap, dtype=float)
        n = AgeingSpecimen.SNAPSHOT_SIZE
        self.specimen.restore(snap[:n])
        self._p[P_KS] = self.specimen.stiffness_n_m
        self.x = snap[n : n + N_STATE].copy()

    @property
    def damage(self) -> float:
        return self.specimen.damage

    # --- a hold --------------------------------------------------------------------
    def hold(self, controller: Controller, mode: str, released) -> dict:
        """``fatigue-bench pause``: a simulation's time stands still while it is held,
        so the next cycle starts from the very state the last one ended in (either
        ``mode``: no time passes for the plant, in its safe state or under control)."""
        while not released():
            time.sleep(0.1)
        return {"bench": "simulated: its time stood still"}

    # --- a cycle -----------------------------------------------------------------
    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        ref = controller.reference
        rng = noise_generator(self.profile.campaign.seed, cycle)
        args = (
            self.x,
            controller.st,
            self._p,
            self._s,
            controller.c,
            controller.p_nom,
            controller.refs,
            rng,
            ref.dt,
            self.profile.control.substeps,
            record,
        )
        # a first compile: the plant's step compiled aside (kernel.py)
        join_aside(controller.st, controller.c, controller.p_nom, controller.refs)
        run_cycle(*args)
        if self.specimen.feel(record[:, K.contact_force_n]):  # its stiffness for what follows
            self._p[P_KS] = self.specimen.stiffness_n_m
        return {"damage": self.damage}
