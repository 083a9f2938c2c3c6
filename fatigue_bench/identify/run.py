"""``fatigue-bench identify``: the experiment run on a bench, the fit, its validation on the
held-out move, and what is written (``identification.json``, ``bench.yaml``, the
record of the experiment, the report's data).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..campaign import assembly
from ..campaign.backend import BenchBackend, BenchStop
from ..control.record import REC, K
from ..plant.params import X_PN, X_PP
from ..plant.simulate import held_state
from ..profile.fields import flatten
from ..profile.loader import apply_overrides, plain
from ..profile.schema import Profile
from ..sim.simulated import SimulatedBench
from ..store.rundir import utc_now
from .experiment import Experiment, ExperimentController, build_experiment
from .fit import Fit, fit_all
from .signals import smooth

#: what the record of the experiment keeps (sensed signals, the command, the law)
KEPT = ("y_meas_m", "p_p_meas_pa", "p_n_meas_pa", "load_meas_n", "u_v", "mode")


class IdentificationStopped(RuntimeError):
    """The bench stopped the experiment (a safety limit, a lost link, an e-stop)."""

    def __init__(self, message: str, samples: int, experiment=None, record=None):
        super().__init__(message)
        self.samples, self.experiment, self.record = samples, experiment, record


@dataclass
class Identification:
    profile: Profile
    experiment: Experiment
    record: np.ndarray
    fit: Fit
    validation: dict = field(default_factory=dict)  # error figures, and the traces
    plant: str = "simulated"

    @property
    def identified(self) -> dict[str, float]:
        """``{bench key: estimate}`` of the parameters the data identified (6 digits)."""
        return {e.parameter.key: float(f"{e.estimate:.6g}")
                for e in self.fit.estimates if e.identifiable}  # fmt: skip

    def geometry_follows(self) -> dict[str, float]:
        """The test's geometry moved with the structure found: a profile places the end of
        its move and its switching threshold against the card's structure (brun2000: 0.4
        mm short of it); where the structure was found elsewhere, both move by as much, so
        that the carriage meets the structure found as the profile meant it to meet the
        card's. Nothing moves where the structure's position was not identified."""
        found = self.identified.get("structure.position_m")
        if found is None:
            return {}
        prof = self.profile
        shift = found - prof.bench.structure.position_m
        return {
            "references.position.end_m": round(prof.references.position.end_m + shift, 7),
            "references.switch.threshold_m": round(prof.references.switch.threshold_m + shift, 7),
        }

    def designed_on(self) -> Profile:
        """The profile with its card replaced by what was identified, its geometry moved
        with the structure found (:meth:`geometry_follows`). A simulated bench
        stays the bench the experiment met: where the card changes, ``plant:`` keeps the
        plant's value (a key ``plant:`` does not state would follow the card)."""
        prof = self.profile
        over = {f"bench.{k}": v for k, v in self.identified.items()}
        over |= self.geometry_follows()
        if self.plant == "simulated":
            true = flatten(prof.true_bench().model_dump(mode="json"))
            over |= {f"plant.{k}": true[k] for k in self.identified}
        return apply_overrides(prof, over, "identify", assembly.CHECKS)


def _restated(prof: Profile, plant: dict) -> Profile:
    """``prof`` with its plant stated in full as ``plant``."""
    over = {f"plant.{k}": v for k, v in plant.items()}
    return apply_overrides(prof, over, "identify", assembly.CHECKS)


def run_experiment(
    profile: Profile, make_bench: Callable[[Profile], BenchBackend], plant: str = "simulated"
) -> tuple[Experiment, np.ndarray]:
    """The experiment run on the bench: its record (NaN where it did not get)."""
    ex = build_experiment(profile)
    bench = make_bench(profile)
    record = np.full((ex.n, REC.size), np.nan)
    try:
        bench.warm_up()
        bench.connect(ex.controller)
        bench.home(ex.controller)
        bench.run_cycle(0, ex.controller, record)
    except BenchStop as stop:
        raise IdentificationStopped(str(stop), stop.samples, ex, record) from None
    finally:
        bench.close()
    return ex, record


def identify_on(
    profile: Profile, make_bench: Callable[[Profile], BenchBackend], plant: str, out: Path
) -> Identification:
    """:func:`identify`, keeping what was measured in ``out`` when the bench stops it."""
    try:
        return identify(profile, make_bench, plant)
    except IdentificationStopped as stop:
        _write_record(stop.experiment, stop.record[: stop.samples], out)
        raise


def identify(
    profile: Profile, make_bench: Callable[[Profile], BenchBackend], plant: str = "simulated"
) -> Identification:
    ex, record = run_experiment(profile, make_bench, plant)
    card = assembly.bench_card(profile)
    sig = smooth(record, ex.dt, card)
    fit = fit_all(ex, sig, card, profile.bench.sensors.position_resolution_m)
    found = Identification(profile, ex, record, fit, plant=plant)
    found.validation = validate(found)
    return found


def _simulate_segment(profile: Profile, ex: Experiment, name: str, start: np.ndarray):
    """The held-out move, in closed loop on the simulated ``profile`` (its plant), from
    the state the bench's sensors gave at its start (``start``: a record's row)."""
    seg = next(s for s in ex.segments if s.name == name)
    rows = ex.controller.refs[seg.start : seg.stop]
    bench = SimulatedBench(profile)
    bench.x = held_state(bench.bench, float(start[K.y_meas_m]))
    bench.x[X_PP], bench.x[X_PN] = start[K.p_p_meas_pa], start[K.p_n_meas_pa]
    rec = np.zeros((rows.shape[0], REC.size))
    bench.run_cycle(0, ExperimentController(ex.press, rows), rec)
    return rec


def validate(found: Identification) -> dict:
    """The held-out moves: the bench's record against the model's (the identified card's,
    and the card's as it was), each in closed loop under the same controller."""
    ex, prof = found.experiment, found.profile
    models = {"identified": _as_plant(prof, found.identified), "card": _as_plant(prof, {})}
    out: dict = {"segments": [], "errors": {}, "traces": {}}
    for seg in ex.of("validation"):
        measured = found.record[seg.start : seg.stop]
        out["segments"].append(seg.name)
        traces = {"measured": measured}
        for name, model in models.items():
            sim = _simulate_segment(model, ex, seg.name, measured[0])
            traces[name] = sim
            err = out["errors"].setdefault(name, {"position_mm": [], "pressure_kpa": []})
            err["position_mm"].append(_rms(sim[:, K.y_meas_m] - measured[:, K.y_meas_m]) * 1e3)
            dp = np.concatenate([sim[:, c] - measured[:, c]
                                 for c in (K.p_p_meas_pa, K.p_n_meas_pa)])  # fmt: skip
            err["pressure_kpa"].append(_rms(dp) / 1e3)
        out["traces"][seg.name] = traces
    for err in out["errors"].values():
        for key, vals in err.items():
            err[key] = float(np.sqrt(np.mean(np.square(vals))))
    return out


def _as_plant(prof: Profile, card: dict[str, float]) -> Profile:
    """A simulated bench whose plant is the card with ``card`` laid over it."""
    return _restated(prof, flatten(prof.bench.model_dump(mode="json")) | card)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def to_json(found: Identification, spec: str | None) -> dict:
    ex = found.experiment
    return {
        "tool": "fatigue-bench identify",
        "profile": spec,
        "plant": found.plant,
        "created_utc": utc_now(),
        "experiment_s": round(ex.duration_s, 3),
        "segments": [
            {"name": s.name, "kind": s.kind, "from_s": s.start * ex.dt, "to_s": s.stop * ex.dt}
            for s in ex.segments
        ],
        "converged": found.fit.converged,
        "message": found.fit.message,
        "residuals_rms": found.fit.residuals,
        "validation_rms": found.validation.get("errors", {}),
        "parameters": {
            e.parameter.key: {
                "estimate": e.estimate,
                "low": e.low,
                "high": e.high,
                "identifiable": e.identifiable,
                "prior": e.prior,
                "unit": e.parameter.unit,
                **({"note": e.note} if e.note else {}),
            }
            for e in found.fit.estimates
        },
    }


def bench_yaml(found: Identification, extends: str, base: Profile) -> str:
    """A profile that extends ``extends`` (loaded: ``base``) and is what the card became:
    every key where :meth:`Identification.designed_on` differs from ``base`` (the card
    found, the plant a simulation keeps, any ``--set`` of the identification)."""
    import yaml

    new, old = flatten(plain(found.designed_on())), flatten(plain(base))
    tree: dict = {}
    for key, value in new.items():
        if key == "name" or old.get(key, object()) == value:
            continue
        node = tree
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    free = [e.parameter.key for e in found.fit.estimates if not e.identifiable]
    head = (
        f"# identified by fatigue-bench identify on {utc_now()} ({found.plant} bench, "
        f"{found.experiment.duration_s:.0f} s of experiment);\n# not identifiable from it, "
        f"the profile's values kept: {', '.join(free) or 'none'}\n"
    )
    if found.plant == "simulated":
        head += "# plant: the simulated bench stays the one the experiment met\n"
    name = {"name": f"{base.name[:53]}-identified"}
    return head + yaml.safe_dump({"extends": extends, **name, **tree}, sort_keys=False)


def _write_record(ex: Experiment, record: np.ndarray, out: Path) -> Path:
    """The experiment's record as measured (sensed signals, the command, the law), with
    time and segment, as ``experiment.parquet``."""
    import pandas as pd

    seg = np.empty(ex.n, dtype=object)
    for s in ex.segments:
        seg[s.start : s.stop] = s.name
    n = record.shape[0]
    cols = {"t_s": np.arange(n) * ex.dt, "segment": seg[:n]}
    cols |= {name: record[:, getattr(K, name)] for name in KEPT}
    path = out / "experiment.parquet"
    pd.DataFrame(cols).to_parquet(path, index=False)
    return path


def write(found: Identification, spec: str | None, base: Profile, out: Path) -> dict[str, Path]:
    """Write what an identification leaves; ``bench.yaml`` (extending ``spec``) only when
    the fit converged and there is a profile file or name to extend."""
    from ..store.files import write_atomic, write_json_atomic

    paths = {"json": out / "identification.json"}
    write_json_atomic(paths["json"], to_json(found, spec))
    paths["record"] = _write_record(found.experiment, found.record, out)
    if found.fit.converged and spec:
        paths["bench"] = out / "bench.yaml"
        write_atomic(paths["bench"], bench_yaml(found, _extends(spec), base).encode())
    return paths


def _extends(spec: str) -> str:
    from ..profile.loader import bundled_profiles, locate

    return spec if spec in bundled_profiles() else str(locate(spec).resolve())
