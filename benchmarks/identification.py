"""Identification on seeded plants the card does not know (issue 28's goals).

Each plant is the default card with, drawn uniformly: +-20 % on the mass, the viscous,
Coulomb and static friction, the valve's conductance, both leaks and both dead volumes;
+-50 % on the specimen's stiffness; +-2 mm on the structure's position (a static friction
drawn below the Coulomb friction is raised to it: the model needs F_s >= F_c). The
``specimen`` profile is identified on each (its compliant structure has a stiffness the
encoder sees). Printed: each goal beside the measured figure, and the baseline of the same
run, the card's own error (what a design without identification starts from).

With ``--robustness SWEEP_DIR`` (a finished ``fatigue-bench sweep --study
studies/robustness.yaml``), it prints instead the design goals from that study's table
and its variants' cycles: on each profile and design, the share of the plants that meet
the goal, the plants counted apart (an invalid draw; a valve that cannot follow the moves,
found before the run on the identified card), and the measured bound where a goal is
missed.

Usage: ``python benchmarks/identification.py [--plants N] [--seed S] [--profile P]``,
``python benchmarks/identification.py --robustness SWEEP_DIR``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()

RELATIVE = {  # key: half-width of the uniform spread (share of the card's value)
    "mass_kg": 0.2,
    "friction.viscous_n_s_m": 0.2,
    "friction.coulomb_n": 0.2,
    "friction.static_n": 0.2,
    "valve.c_max_m3_s_pa": 0.2,
    "valve.c_leak_in_m3_s_pa": 0.2,
    "valve.c_leak_out_m3_s_pa": 0.2,
    "dead_volume_p_m3": 0.2,
    "dead_volume_n_m3": 0.2,
    "structure.stiffness_n_m": 0.5,
}
POSITION_SPREAD_M = 0.002
#: the goals: (bench key, largest error, "rel" or "abs" in the key's unit)
GOALS = (
    ("mass_kg", 0.05, "rel"),
    ("friction.viscous_n_s_m", 0.05, "rel"),
    ("valve.c_max_m3_s_pa", 0.05, "rel"),
    ("structure.stiffness_n_m", 0.05, "rel"),
    ("friction.coulomb_n", 0.10, "rel"),
    ("structure.position_m", 0.0005, "abs"),
)
#: identified, with no goal of their own (printed beside the goals, not counted in them)
NO_GOAL = ("friction.static_n",)
COVERAGE_GOAL = 0.90
DURATION_GOAL_S = 120.0


def draw_plants(profile, n: int, seed: int) -> list[dict]:
    from fatigue_bench.profile.fields import flatten

    card = flatten(profile.bench.model_dump(mode="json"))
    rng = np.random.default_rng(seed)
    plants = []
    for _ in range(n):
        plant = {k: card[k] * (1 + w * rng.uniform(-1, 1)) for k, w in RELATIVE.items()}
        plant["friction.static_n"] = max(plant["friction.static_n"], plant["friction.coulomb_n"])
        plant["structure.position_m"] = card["structure.position_m"] + rng.uniform(
            -POSITION_SPREAD_M, POSITION_SPREAD_M
        )
        plants.append(plant)
    return plants


def identify_one(args) -> dict:
    profile_spec, plant = args
    from fatigue_bench.campaign import assembly
    from fatigue_bench.control.record import K
    from fatigue_bench.identify.run import identify
    from fatigue_bench.profile.loader import apply_overrides, load_profile
    from fatigue_bench.sim.simulated import SimulatedBench

    base = load_profile(profile_spec, assembly.CHECKS)
    prof = apply_overrides(base, {f"plant.{k}": v for k, v in plant.items()}, "bench",
                           assembly.CHECKS)  # fmt: skip
    t0 = time.perf_counter()
    found = identify(prof, SimulatedBench)
    rec = found.record
    return {
        "wall_s": time.perf_counter() - t0,
        "duration_s": found.experiment.duration_s,
        "converged": found.fit.converged,
        "y_min": float(np.nanmin(rec[:, K.y_meas_m])),
        "y_max": float(np.nanmax(rec[:, K.y_meas_m])),
        "load_max": float(np.nanmax(rec[:, K.load_meas_n])),
        "safe": (
            prof.safety.position_min_m,
            prof.safety.position_max_m,
            prof.safety.max_contact_force_n,
        ),  # fmt: skip
        "estimates": {
            e.parameter.key: (e.estimate, e.low, e.high, e.identifiable, e.prior)
            for e in found.fit.estimates
        },  # fmt: skip
        "truth": plant,
        "validation": found.validation["errors"],
    }


def _error(key: str, value: float, truth: float, kind: str) -> float:
    return abs(value - truth) / abs(truth) if kind == "rel" else abs(value - truth)


def report(results: list[dict]) -> None:
    print(f"\n{'goal':32s} {'limit':>9s} {'worst':>9s} {'median':>9s} {'card worst':>11s} "
          f"{'in 95 % CI':>10s}  verdict")  # fmt: skip
    covered = total = 0
    for key, limit, kind in GOALS:
        errs, card_errs, inside, ident = [], [], 0, 0
        for r in results:
            est, low, high, ok, prior = r["estimates"][key]
            truth = r["truth"][key]
            card_errs.append(_error(key, prior, truth, kind))
            if not ok:
                continue
            ident += 1
            errs.append(_error(key, est, truth, kind))
            inside += low <= truth <= high
        covered, total = covered + inside, total + ident
        scale, unit = (100, "%") if kind == "rel" else (1e3, "mm")
        worst = max(errs) if errs else float("nan")
        held = ident == len(results) and worst <= limit
        print(
            f"{key:32s} {limit * scale:8.3g}{unit:1s} {worst * scale:8.3g}{unit:1s} "
            f"{np.median(errs) * scale:8.3g}{unit:1s} {max(card_errs) * scale:10.3g}{unit:1s} "
            f"{inside:4d}/{ident:<4d}  {'held' if held else 'MISSED'}"
            + ("" if ident == len(results) else f" ({len(results) - ident} not identified)")
        )
    for key in NO_GOAL:  # identified too, with no goal of its own: its figures
        found = [r for r in results if r["estimates"][key][3]]
        errs = [abs(r["estimates"][key][0] - r["truth"][key]) / r["truth"][key] for r in found]
        inside = sum(r["estimates"][key][1] <= r["truth"][key] <= r["estimates"][key][2]
                     for r in found)  # fmt: skip
        if errs:
            print(f"{key + ' (no goal)':32s} {'':9s} {max(errs) * 100:8.3g}% "
                  f"{np.median(errs) * 100:8.3g}% {'':11s} {inside:4d}/{len(found):<4d}"
                  + ("" if len(found) == len(results) else
                     f" ({len(results) - len(found)} not identified)"))  # fmt: skip
    share = covered / total if total else float("nan")
    print(
        f"{'truth inside the 95 % interval':32s} {COVERAGE_GOAL * 100:8.3g}% {share * 100:8.3g}%"
        f"{'':31s}{'held' if share >= COVERAGE_GOAL else 'MISSED'}  ({covered}/{total})"
    )
    longest = max(r["duration_s"] for r in results)
    safe = all(lo < r["y_min"] and r["y_max"] < hi and r["load_max"] < fmax
               for r in results for lo, hi, fmax in [r["safe"]])  # fmt: skip
    print(
        f"{'experiment (bench time)':32s} {DURATION_GOAL_S:8.3g}s {longest:8.3g}s"
        f"{'':31s}{'held' if longest <= DURATION_GOAL_S else 'MISSED'}"
    )
    print(
        f"{'inside stroke and safety limits':32s} {'':9s} {str(safe):>9s}"
        f"{'':31s}{'held' if safe else 'MISSED'}"
    )
    for name in ("identified", "card"):
        pos = np.median([r["validation"][name]["position_mm"] for r in results])
        prs = np.median([r["validation"][name]["pressure_kpa"] for r in results])
        print(
            f"held-out moves, {name:10s} model: position {pos:.3g} mm, pressures {prs:.3g} "
            "kPa RMS (median over the plants)"
        )
    print(f"wall time per identification: median {np.median([r['wall_s'] for r in results]):.1f} s")


SHARE_GOAL = 0.95
#: the specimen's goal: load MAE within 1 % of the plateau, the peak load within 2 %
SPECIMEN_MAE, SPECIMEN_PEAK = 0.01, 0.02


def _run(sweep_dir: Path, vid: str):
    from fatigue_bench.store.rundir import RunFolder

    return RunFolder.open(sweep_dir / "variants" / vid).read(finished=True)


def _failed_limits(sweep_dir: Path, ran) -> dict[str, int]:
    """How many of the variants fail each acceptance limit (from their summaries)."""
    count: dict[str, int] = {}
    for vid in ran.loc[ran["status"] == "failed-acceptance", "id"]:
        for name, lim in _run(sweep_dir, vid).summary.acceptance["limits"].items():
            if lim.get("failing_cycles"):
                count[name] = count.get(name, 0) + 1
    return count


def _against_headroom(ran) -> str:
    """Pass, saturation and the governor's hold against the valve opening that following
    the moves takes."""
    parts = []
    governed = ran["u_gov_frac_max"] if "u_gov_frac_max" in ran else 0.0 * ran["u_sat_frac_max"]
    for name, sel in (("< 7 V", ran["u_needed_v"] < 7.0), (">= 7 V", ran["u_needed_v"] >= 7.0)):
        g = ran[sel]
        parts.append(f"{len(g)} plants needing {name} to follow: "
                     f"{int((g['status'] == 'completed').sum())} pass, "
                     f"{int((g['u_sat_frac_max'] > 0).sum())} saturate, "
                     f"{int((governed[sel] > 0).sum())} governed (worst "
                     f"{float(governed[sel].max()) if len(g) else 0.0:.2%} "
                     "of a cycle)")  # fmt: skip
    return "; ".join(parts)


def _against_stiction(ran) -> str:
    """The load MAE against the plant's static friction (stick-slip along the ramps)."""
    import numpy as np

    fs, mae = ran["plant.friction.static_n"], ran["load_mae_n_max"]
    slope = np.polyfit(fs, mae, 1)[0]
    low, high = mae[fs <= 39.0], mae[fs > 39.0]
    held = 250.0 * SPECIMEN_MAE
    return (f"load MAE against static friction: {slope:.3f} N per N, correlation "
            f"{np.corrcoef(fs, mae)[0, 1]:.2f}; 1 % held on {int((low <= held).sum())} of "
            f"{len(low)} plants with F_s <= 39 N, {int((high <= held).sum())} of {len(high)} "
            "above")  # fmt: skip


def robustness(sweep_dir: Path) -> None:
    """The design goals measured on a finished robustness study."""
    import pandas as pd

    from fatigue_bench.outputs.sweep_report import _cannot_follow, arm_keys
    from fatigue_bench.sweep.runs import read_spec

    table = pd.read_parquet(sweep_dir / "variants.parquet")
    for arm, default in (("profile", read_spec(sweep_dir).base["name"]), ("design", "card")):
        if arm not in table:
            table[arm] = default
    table["apart"] = _cannot_follow(table, ["profile", "design"])
    # profile, design, then any named choice the study varies (the release, say)
    arms = arm_keys(table)
    plants = table["draw"].nunique()
    print(f"robustness study {sweep_dir}: {plants} plants drawn, {len(table)} variants")
    print(f"\n{'profile / design':24s} {'goal':44s} {'share':>13s}  {'apart':28s} verdict")
    for key, g in table.groupby(arms, sort=False):
        prof, design = key[0], key[1]
        if len(key) > 2:
            pairs = zip(arms[2:], key[2:], strict=True)
            print(", ".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in pairs))
        invalid = int((g["status"] == "invalid").sum())
        ran = g[g["status"].isin(["completed", "failed-acceptance"])]
        cannot = int(ran["apart"].sum())
        ran = ran[~ran["apart"]]
        if prof == "specimen":
            ok, worst = [], {"mae": 0.0, "peak": 0.0}
            for vid in ran["id"]:
                c = _run(sweep_dir, vid).table(["load_mae_n", "force_peak_n"])
                mae = float(c["load_mae_n"].max()) / 250.0
                peak = float((c["force_peak_n"] - 250.0).abs().max()) / 250.0
                ok.append(mae <= SPECIMEN_MAE and peak <= SPECIMEN_PEAK)
                worst = {"mae": max(worst["mae"], mae), "peak": max(worst["peak"], peak)}
            goal = "load MAE <= 1 %, peak within 2 % (every cycle)"
            every = int((ran["status"] == "completed").sum())
            bound = (f"worst MAE {worst['mae']:.2%}, worst peak {worst['peak']:.2%}; every "
                     f"limit of the profile met on {every}/{len(ran)}; "
                     + _against_stiction(ran))  # fmt: skip
            passed = int(sum(ok))
        else:
            goal = "meets the paper's limits (brun2000's acceptance)"
            passed = int((ran["status"] == "completed").sum())
            bound = (f"worst pos MAE {ran['pos_mae_mm_max'].max():.3g} mm, force max err "
                     f"{ran['force_max_err_n_max'].max():.3g} N, u_sat "
                     f"{ran['u_sat_frac_max'].max():.3g}; " + _against_headroom(ran))  # fmt: skip
        share = passed / len(ran) if len(ran) else float("nan")
        held = share >= SHARE_GOAL
        verdict = "held" if held else ("MISSED" if design == "identified" else "stated")
        apart = f"{invalid} invalid, {cannot} cannot follow"
        print(f"{prof + ' / ' + design:24s} {goal:44s} {passed:3d}/{len(ran):<3d} {share:5.0%}"
              f"  {apart:28s} {verdict}")  # fmt: skip
        print(f"{'':24s}   {bound}")
        if not held:
            print(f"{'':24s}   limits failed: {_failed_limits(sweep_dir, ran)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=10)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--profile", default="specimen")
    ap.add_argument("--robustness", type=Path, help="a finished robustness study's folder")
    args = ap.parse_args()
    if args.robustness:
        robustness(args.robustness)
        return
    from fatigue_bench.campaign import assembly
    from fatigue_bench.profile.loader import load_profile

    plants = draw_plants(load_profile(args.profile, assembly.CHECKS), args.plants, args.seed)
    with mp.get_context("spawn").Pool(2) as pool:
        results = pool.map(identify_one, [(args.profile, p) for p in plants])
    for i, r in enumerate(results):
        worst = max(abs(r["estimates"][k][0] - r["truth"][k]) / abs(r["truth"][k])
                    for k, _, kind in GOALS if kind == "rel")  # fmt: skip
        print(
            f"plant {i:2d}: converged {r['converged']}, worst goal error {worst:.2%}, "
            f"{r['duration_s']:.0f} s of bench time"
        )
    report(results)


if __name__ == "__main__":
    main()
