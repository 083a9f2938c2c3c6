"""Profiles whose references cannot be followed, refused before anything runs."""

from __future__ import annotations

from ..plant.params import BenchParams
from ..profile.bench_schema import Bench
from .config import CycleConfig
from .motion import min_distance_for_velocity, reachable_velocity


def check_references(cfg: CycleConfig, b: Bench) -> list[tuple[str, str]]:
    """``[(field path, reason), ...]`` for references that cannot be run on bench ``b``;
    empty when fine."""
    out: list[tuple[str, str]] = []
    half = b.stroke_m / 2
    pos = cfg.position
    sw = cfg.switch
    ys = b.structure.position_m
    for key in ("start_m", "end_m"):
        val = getattr(pos, key)
        if not -half < val < half:
            out.append(
                (
                    f"references.position.{key}",
                    f"{val} m is beyond the stroke: valid positions lie strictly between "
                    f"-{half} and +{half} m (stroke_m = {b.stroke_m}; positions are in metres)",
                )
            )
    if pos.end_m <= pos.start_m:
        out.append(
            (
                "references.position.end_m",
                f"the forward move goes towards +y, to the structure: end_m ({pos.end_m}) "
                f"must be larger than start_m ({pos.start_m})",
            )
        )
    elif pos.end_m > ys:
        out.append(
            (
                "references.position.end_m",
                f"end_m ({pos.end_m} m) is beyond the structure at {ys} m: the position loop "
                "would press into the structure; end the move at or before it",
            )
        )
    dist = pos.end_m - pos.start_m
    if dist > 0 and dist < min_distance_for_velocity(pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3):
        vr = reachable_velocity(dist, pos.a_max_m_s2, pos.j_max_m_s3)
        out.append(
            (
                "references.position.v_max_m_s",
                f"a move of {dist:.4g} m cannot reach {pos.v_max_m_s} m/s with a_max_m_s2 = "
                f"{pos.a_max_m_s2} and j_max_m_s3 = {pos.j_max_m_s3:.4g}; valid: "
                f"v_max_m_s <= {vr:.4g}, or raise a_max/j_max",
            )
        )
    if not pos.start_m < sw.threshold_m <= pos.end_m:
        out.append(
            (
                "references.switch.threshold_m",
                f"{sw.threshold_m} m is outside the move: the desired position never crosses it; "
                f"valid: start_m < threshold_m <= end_m ({pos.start_m} .. {pos.end_m})"
                + _suggested_threshold(cfg, b),
            )
        )
    return out


def _suggested_threshold(cfg: CycleConfig, b: Bench) -> str:
    """What ``fatigue-bench design`` would pick for this move: where following the
    reference takes no pneumatic force on the forward move ('' when it has none)."""
    from .switching import switch_report

    pos = cfg.position
    trial = cfg.with_switch(threshold_m=pos.end_m)
    try:
        y = switch_report(trial, BenchParams.from_bench(b))["force_neutral_threshold_m"]
    except (ValueError, IndexError, ZeroDivisionError):
        return ""
    if not pos.start_m < y <= pos.end_m:
        return ""
    return f"; for this move, fatigue-bench design suggests threshold_m = {y:.4f}"
