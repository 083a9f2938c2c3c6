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


class AgeingSpecimen:
    """The specimen as both benches age it: each load cycle (a contact, from its start to
    its release) adds the damage of its peak contact force, and the stiffness falls for
    what follows. The simulated bench feels a cycle's record at once (:meth:`feel`), the
    emulator each period (:meth:`feel_one`): the same contacts, the same damage.

    A touch whose peak stays below :data:`OMISSION` of the reference force is not a load
    cycle (the omission level of fatigue counting: the carriage grazing the specimen as it
    releases, a few mN, whose damage is below 1e-12 of a load cycle's).

    ``on`` False (a rigid structure, or the damage law off): nothing ever changes."""

    def __init__(self, on: bool, k0_n_m: float, reference_force_n: float,
                 reference_cycles: float, exponent: float):  # fmt: skip
        self.on, self.k0 = on, k0_n_m
        self.law = (reference_force_n, reference_cycles, exponent)
        self.damage = 0.0
        self.peak = 0.0  # of the contact in progress (0: none)

    @property
    def stiffness_n_m(self) -> float:
        return stiffness(self.k0, self.damage) if self.on else self.k0

    def _released(self) -> bool:
        """The contact in progress has ended: whether it was a load cycle."""
        peak, self.peak = self.peak, 0.0
        if peak < OMISSION * self.law[0]:
            return False
        self.damage = next_damage(peak, self.damage, *self.law)
        return True

    def feel_one(self, force_n: float) -> bool:
        """One sample of the contact force; whether a load cycle ended (the damage grew)."""
        if not self.on:
            return False
        if force_n > 0.0:
            self.peak = max(self.peak, force_n)
            return False
        if self.peak > 0.0:
            return self._released()
        return False

    def feel(self, forces_n) -> bool:
        """The contact force of consecutive samples (what :meth:`feel_one` does to each of
        them); whether a load cycle ended."""
        if not self.on:
            return False
        f = np.asarray(forces_n, dtype=float)
        on = f > 0.0
        ended, i, n = False, 0, f.size
        while i < n:
            if on[i]:
                off = np.flatnonzero(~on[i:])
                j = i + int(off[0]) if off.size else n
                self.peak = max(self.peak, float(f[i:j].max()))
            else:
                if self.peak > 0.0:
                    ended |= self._released()
                more = np.flatnonzero(on[i:])
                j = i + int(more[0]) if more.size else n
            i = j
        return ended

    def snapshot(self) -> list[float]:
        return [self.damage, self.peak]

    def restore(self, damage: float, peak: float) -> None:
        self.damage, self.peak = float(damage), float(peak)
