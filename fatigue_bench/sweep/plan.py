"""Planning a sweep: the study file and options into variants, and the sweep folder.

Every rule of a sweep's folder lives here: a new sweep never overwrites a folder, a
resumed one reads its own specification, and both hold the folder's lock while they run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..campaign.inputs import load_checked
from ..profile.errors import InputError
from ..profile.loader import plain
from ..spec.statistics import HEADLINE
from ..store.files import FolderLock, make_empty_folder
from ..store.rundir import new_run_dir, utc_now
from .runs import SweepSpec, build_variants, read_spec, write_spec
from .study import Study, load_study
from .values import parse_dispersion, parse_values

#: the most variants one sweep may have
MAX_VARIANTS = 100_000
METRICS = [f"{name}_{agg}" for name in HEADLINE for agg in ("mean", "max")]


@dataclass
class SweepRequest:
    """What the command line (or a study file) asks for."""

    profile: str | None = None
    vary: dict[str, str] = field(default_factory=dict)  # key -> "V1,V2" or "A:B:STEP"
    disperse: dict[str, str] = field(default_factory=dict)  # key -> "+-X%" or "lognormal(S)"
    samples: int = 1
    cycles: int | None = None
    out: Path | None = None
    study: Path | None = None
    metric: str | None = None


@dataclass
class SweepPlan:
    folder: Path
    spec: SweepSpec
    metric: str
    lock: FolderLock

    @property
    def keys(self) -> list[str]:
        return sorted({k for v in self.spec.variants for k in v["params"]})


#: the variants are ranked by the first of these the base profile judges (its worst cycle)
RANKED_BY = ("force_max_err_n", "load_max_err_n", "load_mae_n", "force_mae_n", "pos_mae_mm")


def default_metric(profile) -> str:
    """What a sweep ranks its variants by when it is not told: the worst cycle's error
    that the base profile judges (a load-controlled profile judges the load, not the
    force the chambers push), else the force's largest error."""
    judged = [name for name in RANKED_BY if name in profile.acceptance]
    judged += [name for name in HEADLINE if name in profile.acceptance]
    return f"{(judged or ['force_max_err_n'])[0]}_max"


def _metric(chosen: str) -> str:
    if chosen not in METRICS:  # said before the sweep runs, not after
        raise InputError.single(
            "--metric",
            f"'{chosen}' is not a column of the sweep table; valid: {', '.join(METRICS)}",
        )
    return chosen


def _lock(folder: Path, command: str) -> FolderLock:
    lock = FolderLock(folder, "sweep.lock")
    lock.acquire(command, utc_now())
    return lock


def plan(req: SweepRequest, command: str = "") -> SweepPlan:
    """A new sweep: its variants, and its folder created and locked."""
    st, st_grid, st_disp = load_study(req.study) if req.study else (Study(), {}, {})
    base = load_checked(req.profile or st.profile or "brun2000")
    metric = _metric(req.metric or st.metric or default_metric(base))
    grid = {key: parse_values(key, text) for key, text in req.vary.items()}
    for key, values in st_grid.items():
        grid.setdefault(key, values)
    disp = {key: parse_dispersion(text) for key, text in req.disperse.items()}
    for key, frac in st_disp.items():
        disp.setdefault(key, frac)
    n_samples = req.samples if req.samples > 1 else st.samples
    if disp and n_samples < 2:
        n_samples = 2
    count = n_samples
    for values in grid.values():
        count *= len(values)
    if count > MAX_VARIANTS:
        raise InputError.single(
            "--vary", f"the grid makes {count} variants; at most {MAX_VARIANTS} in one sweep"
        )
    seed = base.campaign.seed if st.seed is None else st.seed
    ncyc = req.cycles or st.cycles or base.campaign.cycles
    label = f"--vary or {req.study}" if req.study else "--vary"
    variants = build_variants(base, grid, disp, n_samples, seed, label)
    folder = req.out or new_run_dir(Path(base.outputs.directory), f"sweep-{base.name}")
    make_empty_folder(folder, "sweep folder", f"continue it with --resume {folder}")
    lock = _lock(folder, command)
    spec = SweepSpec(
        plain(base),
        ncyc,
        variants,
        {k: list(v) for k, v in grid.items()},
        disp,
        n_samples,
        seed,
        metric,
    )
    write_spec(folder, spec)
    return SweepPlan(folder, spec, metric, lock)


def reopen(folder: Path, metric: str | None, command: str = "") -> SweepPlan:
    """A sweep folder to resume (its own specification), locked."""
    spec = read_spec(folder)
    lock = _lock(folder, command)
    return SweepPlan(folder, spec, _metric(metric or spec.metric or "force_max_err_n_max"), lock)
