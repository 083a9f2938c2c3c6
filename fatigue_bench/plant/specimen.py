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
