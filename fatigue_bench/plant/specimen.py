"""The specimen's damage law and failure criteria (pure functions of the cycle's load).

Continuum damage in the form of Kachanov: each cycle adds

    dD = (F_peak / ((1 - D) F_ref))^m / N_ref

where ``F_peak`` is the cycle's peak contact force, ``F_ref`` and ``N_ref`` the
reference force and the number of cycles to failure at it (no acceleration), and
``m`` the exponent (Basquin's). The ``(1 - D)`` is the loss of the section
that carries the load: under force control the remaining material works harder
as damage grows, so damage accelerates. The specimen's stiffness is
``k = k0 (1 - D)``. The specimen has failed when ``k / k0`` falls below
``failure_stiffness_ratio``, or when the cycle's peak load is below
``failure_load_ratio`` of the plateau (it no longer carries the load).
"""

from __future__ import annotations

import numpy as np


def damage_increment(
    peak_force_n: float,
    damage: float,
    reference_force_n: float,
    reference_cycles: float,
    exponent: float,
) -> float:
    """The damage one cycle adds (dimensionless), for a peak contact force ``peak_force_n``."""
    if peak_force_n <= 0.0 or damage >= 1.0:
        return 0.0
    effective = peak_force_n / ((1.0 - damage) * reference_force_n)
    return effective**exponent / reference_cycles


def next_damage(
    peak_force_n: float,
    damage: float,
    reference_force_n: float,
    reference_cycles: float,
    exponent: float,
) -> float:
    """The damage after one more cycle (capped at 1)."""
    inc = damage_increment(peak_force_n, damage, reference_force_n, reference_cycles, exponent)
    return min(1.0, damage + inc)


def stiffness(k0: float, damage: float) -> float:
    """The damaged specimen's stiffness (N/m); never exactly zero (the plant needs k > 0)."""
    return max(k0 * (1.0 - damage), k0 * 1e-6)


def failure_reason(
    stiffness_ratio: float,
    peak_load_n: float,
    plateau_n: float,
    failure_stiffness_ratio: float,
    failure_load_ratio: float,
) -> str:
    """Why the specimen has failed, or '' if it has not."""
    if stiffness_ratio < failure_stiffness_ratio:
        return (
            f"specimen failed: stiffness down to {stiffness_ratio:.1%} of the reference "
            f"cycle's (threshold {failure_stiffness_ratio:.0%})"
        )
    if peak_load_n < failure_load_ratio * plateau_n:
        return (
            f"specimen failed: it carried {peak_load_n:.0f} N, less than "
            f"{failure_load_ratio:.0%} of the {plateau_n:g} N plateau"
        )
    return ""


def cycles_to_failure(
    peak_force_n: float,
    reference_force_n: float,
    reference_cycles: float,
    exponent: float,
    failure_damage: float,
) -> float:
    """The law's life at a constant peak force: the cycles until the damage reaches
    ``failure_damage``, integrating ``(1 - D)^m dD = (F / F_ref)^m dN / N_ref``:
    ``N = N_ref (F_ref / F)^m (1 - (1 - D_f)^(m + 1)) / (m + 1)``."""
    m = exponent
    share = (1.0 - (1.0 - failure_damage) ** (m + 1.0)) / (m + 1.0)
    return reference_cycles * (reference_force_n / peak_force_n) ** m * share


#: a touch below this share of the reference force is not a load cycle
OMISSION = 1e-3
#: a swing of the contact force below this share of the reference force is no turning
#: point (the load loop's ripple, a few newtons, is not a load cycle)
HYSTERESIS = 0.05
#: the turning points a contact in progress keeps (rainflow's residue; a constant
#: amplitude or a block programme keeps four or five)
RESIDUE = 32


class AgeingSpecimen:
    """The specimen as both benches age it, by the load cycles of its contact force.

    A contact from rest to rest is a load cycle of its peak, as the law says. The load
    cycles within a contact (a waveform's, a test that stays in contact) are counted by
    rainflow as they close, from the force's turning points (:mod:`.turns`): each adds
    the damage of a cycle of its range, so that a specimen ages while it stays in
    contact. At the release what is left (the residue: from rest to the contact's peak
    and back, and any turning point not closed) counts, each swing as half a cycle of its
    range; a plain contact, 0 -> peak -> 0, is exactly one cycle of its peak. The stiffness
    falls for what follows. The simulated bench feels a cycle's record at once
    (:meth:`feel`), the emulator each period (:meth:`feel_one`): the same events, the
    same damage.

    A touch whose peak stays below :data:`OMISSION` of the reference force is not a load
    cycle (the omission level of fatigue counting: the carriage grazing the specimen as it
    releases, a few mN, whose damage is below 1e-12 of a load cycle's).

    ``on`` False (a rigid structure, or the damage law off): nothing ever changes."""

    #: the snapshot: damage, the turning points' state, how many kept, the points kept
    SNAPSHOT_SIZE = 1 + 3 + 1 + RESIDUE

    def __init__(self, on: bool, k0_n_m: float, reference_force_n: float,
                 reference_cycles: float, exponent: float):  # fmt: skip
        self.on, self.k0 = on, k0_n_m
        self.law = (reference_force_n, reference_cycles, exponent)
        self.damage = 0.0
        self.state = np.zeros(3)  # in contact, rising, candidate (plant/turns.py)
        self.points: list[float] = []  # the contact's residue of turning points
        self._buf = (np.zeros(2), np.zeros(2, dtype=np.int64))
        self._one = np.zeros(1)  # the emulator's sample

    @property
    def stiffness_n_m(self) -> float:
        return stiffness(self.k0, self.damage) if self.on else self.k0

    @property
    def peak(self) -> float:
        """The peak of the contact in progress so far (0: none)."""
        if not self.state[0]:
            return 0.0
        return max(self.points + [self.state[2]])

    def _cycle(self, range_n: float) -> None:
        self.damage = next_damage(range_n, self.damage, *self.law)

    def _close(self) -> bool:
        """Rainflow's four-point rule on the residue: the load cycles it closes."""
        s, closed = self.points, False
        while len(s) >= 4:
            a, b, c, d = s[-4:]
            inner = abs(b - c)
            if inner <= abs(a - b) and inner <= abs(c - d) or len(s) > RESIDUE:
                self._cycle(inner)  # (past RESIDUE points: the newest pair, closed or not)
                del s[-3:-1]
                closed = True
            else:
                break
        return closed

    def _released(self) -> bool:
        """The contact in progress has ended: whether its residue was a load cycle."""
        self.points.append(0.0)
        if max(self.points) < OMISSION * self.law[0]:
            self.points = []
            return False
        self._close()
        s, self.points = self.points, []
        # each swing half a cycle at the damage before them: 0 -> peak -> 0 is exactly
        # one cycle of its peak (0.5 (x + x) == x)
        before = self.damage
        halves = sum(damage_increment(float(x), before, *self.law) for x in np.abs(np.diff(s)))
        self.damage = min(1.0, before + 0.5 * halves)
        return True

    def feel(self, forces_n) -> bool:
        """The contact force of consecutive samples; whether a load cycle ended (the
        damage grew)."""
        if not self.on:
            return False
        from .turns import RELEASE, START, turns

        f = np.ascontiguousarray(forces_n, dtype=float)
        if f.size * 2 > self._buf[0].size:
            self._buf = (np.zeros(2 * f.size), np.zeros(2 * f.size, dtype=np.int64))
        values, kinds = self._buf
        n = turns(f, self.state, HYSTERESIS * self.law[0], values, kinds)
        ended = False
        for i in range(n):
            if kinds[i] == START:
                self.points = [0.0]
            elif kinds[i] == RELEASE:
                ended |= self._released()
            else:
                self.points.append(float(values[i]))
                ended |= self._close()
        return ended

    def feel_one(self, force_n: float) -> bool:
        """One sample of the contact force; whether a load cycle ended (the damage grew)."""
        if not self.on:
            return False
        self._one[0] = force_n
        return self.feel(self._one)

    def snapshot(self) -> list[float]:
        kept = self.points[-RESIDUE:]
        return [self.damage, *self.state, float(len(kept)), *kept,
                *[0.0] * (RESIDUE - len(kept))]

    def restore(self, snap) -> None:
        snap = [float(x) for x in snap]
        self.damage = snap[0]
        self.state = np.array(snap[1:4])
        self.points = snap[5 : 5 + int(snap[4])]
