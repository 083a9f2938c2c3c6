"""An S-N study of a sweep's specimens: each specimen's life at its load, the curve fitted
two ways (ASTM E739 and maximum likelihood with run-outs), at which R ratio and with which
mean-stress correction, and Miner's sum at the end of each test against the stated curve.

A variant is a specimen when its test ended by its failure, as a run-out, or (on a
specimen) at the planned count: a life known to be longer, censored like a run-out. Its
amplitude is the mean over its cycles of the measured load amplitude (a stress in MPa
when the profile gives the specimen's area), its life the cycle its test ended at.
Where the base profile's specimen follows the simulation's damage law, the law's own
median curve is the truth a fit should find.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..plant.specimen import cycles_to_failure
from .counting import equivalent_amplitude
from .sn_fit import SNFit, fit_e739, fit_mle


@dataclass
class SNStudy:
    amplitude: np.ndarray
    life: np.ndarray
    failed: np.ndarray
    unit: str  # "MPa" or "N"
    fits: list[SNFit]
    truth: tuple[float, float] | None  # (C, m) of N = C S^-m, the damage law's median
    why_no_fit: str = ""
    ids: list[str] = field(default_factory=list)  # each specimen's identity (or variant)
    miner: np.ndarray | None = None  # Miner's sum at each test's end (NaN: no curve)
    r_ratio: float = float("nan")  # the measured R, mean over the specimens
    #: the mean-stress correction the amplitudes were taken with
    correction: str = "none"

    def miner_at_failure(self) -> np.ndarray:
        """Miner's sums of the specimens that failed (against the stated curve)."""
        if self.miner is None:
            return np.zeros(0)
        m = self.miner[self.failed]
        return m[np.isfinite(m)]

    def record(self) -> dict:
        """The study's record: the method of each fit, at which R and with which
        correction, and the specimens (identity, amplitude, life, failed, Miner's sum)."""
        miner = self.miner if self.miner is not None else np.full(self.life.size, np.nan)
        return {
            "unit": self.unit,
            "r_ratio": self.r_ratio,
            "mean_stress_correction": self.correction,
            "fits": fit_rows(self),
            "why_no_fit": self.why_no_fit,
            "specimens": [
                {"id": i, "amplitude": float(a), "life": float(n), "failed": bool(f),
                 "miner_sum": None if not np.isfinite(d) else float(d)}
                for i, a, n, f, d in zip(self.ids, self.amplitude, self.life, self.failed,
                                         miner, strict=True)
            ],  # fmt: skip
        }

    def true_life(self, amplitude) -> np.ndarray:
        c, m = self.truth
        return c * np.asarray(amplitude, float) ** -m


def _truth(base: dict, stress: bool, r_ratio: float) -> tuple[float, float] | None:
    """The damage law's median S-N curve ``(C, m)`` in amplitudes, for a load that
    returns to zero each cycle (R = 0: the peak is twice the amplitude)."""
    d = base.get("bench", {}).get("structure", {})
    law = d.get("damage", {})
    if d.get("kind") != "specimen" or not law.get("enabled") or abs(r_ratio) > 0.05:
        return None
    m = float(law["exponent"])
    life_at_1 = cycles_to_failure(2.0, float(law["reference_force_n"]),
                                  float(law["reference_cycles"]), m,
                                  1.0 - float(law["failure_stiffness_ratio"]))  # fmt: skip
    c = life_at_1  # N(S = 1 N) = C
    if stress:  # S in MPa: F = S x area
        c *= float(base["specimen"]["area_mm2"]) ** -m
    return c, m


def sn_study(table: pd.DataFrame, base: dict) -> SNStudy | None:
    """The specimens of a sweep table and their fits (None: the sweep is no S-N study)."""
    if "end" not in table:
        return None
    ended = ["specimen-failure", "run-out"]
    structure = base.get("bench", {}).get("structure", {})
    if structure.get("kind") == "specimen":
        ended.append("completed")  # stopped at the planned count, short of a run-out: censored
    rows = table[table["end"].isin(ended)]
    ageing = structure.get("damage", {}).get("enabled")
    if rows.empty or not (ageing or (rows["end"] == "specimen-failure").any()):
        return None  # specimens that cannot fail, none failed: a study of something else
    stress = bool(rows["stress_amplitude_mpa_mean"].notna().all())
    col = "stress_amplitude_mpa_mean" if stress else "load_amplitude_n_mean"
    amplitude = rows[col].to_numpy(float)
    amplitude, correction = _corrected(amplitude, rows, base, stress)
    # a life in load cycles: each campaign cycle of a waveform carries several
    wave = (base.get("references", {}).get("force", {}) or {}).get("waveform") or {}
    life = rows["end_cycle"].to_numpy(float) * float(wave.get("cycles") or 1)
    failed = (rows["end"] == "specimen-failure").to_numpy()
    fits, why = [], ""
    try:
        fits = [fit_e739(amplitude[failed], life[failed]), fit_mle(amplitude, life, failed)]
    except ValueError as exc:
        why = str(exc)
    r = float(np.nanmean(rows["load_r_ratio_mean"].to_numpy(float)))
    vid = rows["id"] if "id" in rows else pd.Series([""] * len(rows))
    sid = rows["specimen_id"] if "specimen_id" in rows else vid
    ids = [str(s) if isinstance(s, str) and s != "not stated" else str(v)
           for s, v in zip(sid, vid, strict=True)]  # fmt: skip
    miner = rows["miner_sum"].to_numpy(float) if "miner_sum" in rows else None
    truth = _truth(base, stress, r) if correction == "none" else None
    return SNStudy(amplitude, life, failed, "MPa" if stress else "N", fits, truth, why, ids,
                   miner, r, correction)  # fmt: skip


def _corrected(amplitude: np.ndarray, rows: pd.DataFrame, base: dict, stress: bool
               ) -> tuple[np.ndarray, str]:  # fmt: skip
    """The amplitudes taken to R = -1 by the base profile's mean-stress correction (its
    S-N curve's ``mean_stress``), and the correction's name ("none": as measured)."""
    sp = base.get("specimen", {}) or {}
    curve = sp.get("sn_curve") or {}
    how = curve.get("mean_stress") or "none"
    if how == "none" or "load_mean_n_mean" not in rows:
        return amplitude, "none"
    area = float(sp.get("area_mm2") or 1.0)
    mean = rows["load_mean_n_mean"].to_numpy(float) / (area if stress else 1.0)
    ultimate = float(sp.get("ultimate_strength_mpa") or 0.0) * (1.0 if stress else area)
    eq = equivalent_amplitude(amplitude, mean, how, ultimate, curve.get("walker_gamma") or 0.5)
    return eq, f"{how} (amplitudes taken to R = -1)"


def fit_rows(study: SNStudy) -> list[dict]:
    """One row per fit (and the truth): the numbers of the fit table."""
    rows = []
    for f in study.fits:
        se_m = float(np.sqrt(f.cov[1, 1]))
        rows.append({"fit": f.method, "m": f.exponent, "m_se": se_m,
                     "A": f.intercept, "sigma_log10N": f.sigma,
                     "failures": f.failures, "runouts": f.runouts})  # fmt: skip
    if study.truth is not None:
        c, m = study.truth
        rows.append({"fit": "the damage law (simulated truth)", "m": m, "m_se": None,
                     "A": float(np.log10(c)), "sigma_log10N": None,
                     "failures": None, "runouts": None})  # fmt: skip
    return rows


