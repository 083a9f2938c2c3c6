"""Sweeps and Monte Carlo studies: many independent campaigns, run by dask.

A sweep folder holds ``sweep.json`` (the specification and its variants), one
ordinary run folder per variant under ``variants/``, and the table of all
variants (``variants.parquet`` and ``.csv``). Variants run on dask: its
multiprocessing scheduler on this machine by default, or an existing
``dask.distributed`` cluster given by its address. A failed variant is recorded
and the others go on; a resumed sweep skips the variants already completed.
"""

from __future__ import annotations

import itertools
import json
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import children
from ..campaign.inputs import apply_checked, load_checked
from ..campaign.session import finished_and_whole, new_run, refuse_changes, resume_run
from ..profile.errors import InputError
from ..profile.loader import plain
from ..profile.schema import Profile
from ..references.feasibility import cycle_feasibility
from ..sim.priming import prime
from ..sim.simulated import SimulatedBench
from ..spec.statistics import HEADLINE
from ..store.files import atomic_writer, write_json_atomic
from ..store.rundir import RunFolder
from .values import ARMS, Dispersion, as_dispersion, check_arm, dotted
from .workers import expected_cycles, on_cluster, on_processes

DONE = ("completed", "failed-acceptance")
INTERRUPTED = "interrupted"


def build_variants(
    base: Profile,
    vary: dict[str, list],
    disperse: dict[str, Dispersion],
    samples: int,
    seed: int,
    label: str = "--vary",
) -> list[dict]:
    """The grid of ``vary`` crossed with ``samples`` random dispersions (seeded)."""
    arms = {k: v for k, v in vary.items() if k in ARMS}
    vary = {k: v for k, v in vary.items() if k not in ARMS}
    bases = _arm_profiles(base, arms, label)
    lookups = {spec: _lookup(prof) for spec, prof in bases.items()}
    for spec, prof in bases.items():
        data = lookups[spec]
        # every key must exist (one error lists all the wrong ones, with "did you mean")
        apply_checked(
            prof,
            {k: dotted(data, k, None) for k in [*vary, *disperse]},
            label,
        )
    laws = {key: as_dispersion(how) for key, how in disperse.items()}
    grid, arm_points = _points(vary), _points(arms)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, 8])))
    variants = []
    for point in grid:
        for _ in range(samples if disperse else 1):
            drawn = {key: law.variate(rng) for key, law in laws.items()}
            for arm in arm_points:
                data = lookups[arm.get("profile")]
                params = {**arm, **point}
                for key, z in drawn.items():
                    params[key] = laws[key].apply(point.get(key, dotted(data, key)), z)
                variants.append({"id": f"v{len(variants) + 1:04d}", "params": params,
                                 "draw": len(variants) // len(arm_points)})  # fmt: skip
    return variants


def _points(values: dict[str, list]) -> list[dict]:
    """Every combination of ``values`` (one empty point when there is none)."""
    return [dict(zip(values, combo, strict=True)) for combo in itertools.product(*values.values())]


def _lookup(prof: Profile) -> dict:
    """A profile's keys as a sweep names them (a plant.* key's nominal is the plant's
    value: stated, or the card's)."""
    return {**plain(prof), "plant": prof.true_bench().model_dump(mode="json")}


def _arm_profiles(base: Profile, arms: dict[str, list], label: str) -> dict:
    """``{profile spec or None: profile}`` of the sweep's arms, their values checked."""
    for key, values in arms.items():
        check_arm(key, values, label)
    out = {None: base}
    for spec in arms.get("profile", []):
        out[spec] = load_checked(str(spec))
    return out


def without_arms(params: dict) -> dict:
    return {k: v for k, v in params.items() if k not in ARMS}


@dataclass
class SweepSpec:
    base: dict  # the resolved base profile (plain data)
    cycles: int
    variants: list[dict]
    vary: dict
    disperse: dict
    samples: int
    seed: int
    metric: str | None = None  # the statistic of interest (sweeps before it: the default)

    def to_json(self) -> dict:
        return self.__dict__

    @classmethod
    def from_json(cls, data: dict) -> SweepSpec:
        return cls(**data)


def run_variant(sweep_dir: str, spec_base: dict, cycles: int, variant: dict) -> dict:
    """Run (or resume, or skip) one variant; never raises: failures become a row."""
    folder = Path(sweep_dir) / "variants" / variant["id"]
    row = {
        "id": variant["id"],
        "draw": variant.get("draw"),  # the plant drawn: its arms share it
        **variant["params"],
        "status": "error",
        "reason": "",
        "completed_cycles": 0,
        "failing_cycles": None,
    }
    if children.stop_requested():
        row.update(status=INTERRUPTED, reason="not started: the sweep was interrupted")
        return row
    with children.variant_running():
        return _run_variant(folder, spec_base, cycles, variant, row)


def _run_variant(folder: Path, spec_base: dict, cycles: int, variant: dict, row: dict) -> dict:
    try:
        params = variant["params"]
        spec = params.get("profile")
        base = load_checked(str(spec)) if spec else Profile.model_validate(spec_base)
        prof = apply_checked(
            base,
            {
                **without_arms(params),
                "campaign.cycles": cycles,
                "name": f"{base.name}-{variant['id']}",
                # every specimen its own identity: the study's label and the variant's
                **({"specimen.id": f"{base.specimen.id}-{variant['id']}"}
                   if base.specimen.id else {}),  # fmt: skip
            },
            "--vary",
        )
        run = RunFolder.open(folder)
        if run.manifest_path.is_file():
            manifest = run.read_manifest(sealed=True)
            if manifest.status in DONE:
                # a variant done is taken as it is only if it is still what it ran
                refuse_changes(folder, manifest, load_checked(run.profile_path))
                if finished_and_whole(run, manifest):
                    return _row(folder, row)
            session = resume_run(folder, load_checked, lambda _plant: SimulatedBench)
        else:
            if params.get("design") == "identified":
                prof = _identified(prof, folder)
            session = new_run(prof, SimulatedBench, "simulated", folder, prime=prime)
        session.run(children.stop_requested)
        return _row(folder, row)
    except InputError as exc:
        row.update(status="invalid", reason=str(exc).replace("\n", " "))
    except Exception as exc:  # noqa: BLE001  (one variant's failure must not stop the sweep)
        row.update(
            status="error",
            reason=f"{type(exc).__name__}: {exc}",
            trace=traceback.format_exc(limit=3),
        )
    return row


def _identified(prof: Profile, folder: Path) -> Profile:
    """The variant's bench identified first (into ``<variant>-identify/``), the controller
    designed on what was found."""
    from ..identify.run import identify, write

    found = identify(prof, SimulatedBench)
    out = folder.with_name(folder.name + "-identify")
    out.mkdir(parents=True, exist_ok=True)
    write(found, None, prof, out)
    if not found.fit.converged:
        raise InputError.single("identify", f"the fit did not converge: {found.fit.message}")
    return found.designed_on()


#: the per-cycle fatigue quantities a variant's row carries (their means over its cycles)
FATIGUE_COLUMNS = ("load_amplitude_n", "load_mean_n", "load_r_ratio", "loop_energy_mj")


def _row(folder: Path, row: dict) -> dict:
    run = RunFolder.open(folder).read(finished=True)
    summary, manifest = run.summary, run.manifest
    row.update(
        status=manifest.status,
        reason=manifest.reason,
        completed_cycles=summary.completed_cycles,
        failing_cycles=summary.acceptance["failing_cycles"],
    )
    for name in HEADLINE:
        s = summary.statistics.get(name, {})
        row[f"{name}_mean"] = s.get("mean")
        row[f"{name}_max"] = s.get("max")
    # what an S-N study needs of each specimen: how its test ended, when, at what load
    end = summary.end
    row["end"], row["end_cycle"] = (end.how, end.cycle) if end else (None, None)
    for name in FATIGUE_COLUMNS:
        row[f"{name}_mean"] = summary.statistics.get(name, {}).get("mean")
    record = summary.test_record or {}
    if record.get("load_frequency_hz"):  # a waveform: the load cycles' amplitude, mean, R
        row["load_amplitude_n_mean"], row["load_mean_n_mean"] = (
            record.get("load_amplitude_n"), record.get("load_mean_n"))  # fmt: skip
        row["load_r_ratio_mean"] = record.get("r_ratio")
    row["specimen_id"], row["miner_sum"] = record.get("specimen_id"), record.get("miner_sum")
    # can the plant follow the moves, as far as the card the controller was designed on
    # knows it (the identified one, on an identified design)
    feas = cycle_feasibility(*_card_of(run.profile))
    row["u_needed_v"], row["follows"] = feas.u_needed_v, feas.follows
    area = run.resolved.get("specimen.area_mm2")
    amp = row["load_amplitude_n_mean"]
    row["stress_amplitude_mpa_mean"] = amp / area if area and amp is not None else None
    return row


def _card_of(data: dict):
    from ..campaign import assembly

    prof = Profile.model_validate(data)
    return assembly.cycle_config(prof), assembly.bench_card(prof)


def execute(
    sweep_dir: Path,
    spec: SweepSpec,
    scheduler: str,
    n_workers: int,
    on_variant: Callable[[dict], None] | None = None,
) -> pd.DataFrame:
    """Run every variant on dask and write the table of all variants.

    ``on_variant`` is called in this process with each variant's row as it finishes
    (in completion order), for a progress display. A signal stops the variants in
    progress after their cycle; the table then marks them ``interrupted`` (see
    :func:`interrupted`) and ``--resume`` continues them.
    """
    notify = on_variant or (lambda row: None)
    args = [(str(sweep_dir), spec.base, spec.cycles, v) for v in spec.variants]
    costs = [expected_cycles(spec.base, spec.cycles, v["params"]) for v in spec.variants]
    if scheduler == "processes":
        rows = on_processes(run_variant, args, costs, n_workers, notify)
    elif scheduler.startswith(("tcp://", "tls://")):
        rows = on_cluster(run_variant, args, costs, scheduler, notify)
    else:
        raise InputError.single(
            "--scheduler",
            f"'{scheduler}': valid: processes, or the address of a dask scheduler such as "
            "tcp://HOST:8786",
        )
    table = pd.DataFrame(rows).sort_values("id").reset_index(drop=True)
    table = table.drop(columns=[c for c in ("trace",) if c in table])
    with atomic_writer(sweep_dir / "variants.parquet", fsync=False) as f:
        table.to_parquet(f, index=False)
    with atomic_writer(sweep_dir / "variants.csv", fsync=False) as f:
        f.write(table.to_csv(index=False).encode())
    return table


def interrupted(table: pd.DataFrame) -> int:
    """How many variants a signal stopped or kept from starting (then resume the sweep)."""
    return int((table["status"] == INTERRUPTED).sum())


def write_spec(sweep_dir: Path, spec: SweepSpec) -> None:
    write_json_atomic(sweep_dir / "sweep.json", spec.to_json())


def read_spec(sweep_dir: Path) -> SweepSpec:
    path = sweep_dir / "sweep.json"
    if not path.is_file():
        raise InputError.single(str(sweep_dir), "is not a sweep folder (no sweep.json)")
    try:
        return SweepSpec.from_json(json.loads(path.read_text()))
    except (ValueError, TypeError) as exc:  # not JSON, or not a sweep's specification
        raise InputError.single(
            str(path), f"is not a sweep specification this version can read ({exc})"
        ) from None


@dataclass(frozen=True)
class SweepVerdict:
    """What a finished sweep table says: the best passing variant and the exit code."""

    ran: int
    best: dict | None  # the passing variant with the smallest metric, or None
    exit_code: int  # 0 all pass; 1 some fail acceptance; 2 some are invalid; 3 some failed


def judge(table: pd.DataFrame, metric: str) -> SweepVerdict:
    status = table["status"]
    ran = int(status.isin(DONE).sum())
    passing = table[status == "completed"]
    best = None
    if len(passing) and metric in passing and passing[metric].notna().any():
        best = passing.loc[passing[metric].idxmin()].to_dict()
    if (status == "invalid").any():
        code = 2
    elif status.isin(["error", "aborted"]).any():
        code = 3
    elif (status == "failed-acceptance").any():
        code = 1
    else:
        code = 0
    return SweepVerdict(ran, best, code)
