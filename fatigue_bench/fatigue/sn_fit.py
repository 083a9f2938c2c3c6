"""S-N (Woehler) curves fitted to specimens' lives, two ways.

The model is Basquin's line in logarithms, ``log10 N = A + B log10 S`` (``S`` the load
or stress amplitude, ``N`` the cycles to failure), with a normal scatter of ``log10 N``
about it (standard deviation ``sigma``); the exponent of ``N = C S^-m`` is ``m = -B``.

* :func:`fit_e739`: ASTM E739, least squares of ``log N`` on ``log S`` over the failures
  (run-outs are left out, as the practice says), and the confidence band of the whole
  median line, ``+- sqrt(2 F(0.95; 2, k - 2))`` standard errors of the line.
* :func:`fit_mle`: maximum likelihood over every specimen, a run-out counting as a
  censored life (it would have failed later: the probability of a longer life), and the
  band from the inverse of the observed information, ``+- sqrt(chi2(0.95; 2))``
  standard errors (the same band for large samples).

Neither band is drawn beyond the tested amplitudes: the line is not extrapolated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CONFIDENCE = 0.95


@dataclass(frozen=True)
class SNFit:
    """A fitted S-N line and its confidence band."""

    method: str
    intercept: float  # A
    slope: float  # B
    sigma: float  # of log10 N about the line
    cov: np.ndarray  # of (A, B)
    band_factor: float  # half-width of the band in standard errors of the line
    tested: tuple[float, float]  # the smallest and largest amplitude tested
    failures: int
    runouts: int

    @property
    def exponent(self) -> float:
        """Basquin's ``m`` of ``N = C S^-m``."""
        return -self.slope

    def median_life(self, amplitude) -> np.ndarray:
        return 10.0 ** (self.intercept + self.slope * np.log10(np.asarray(amplitude, float)))

    def band(self, amplitude) -> tuple[np.ndarray, np.ndarray]:
        """The band's lives (low, high) at ``amplitude``; NaN outside the tested range."""
        s = np.asarray(amplitude, dtype=float)
        x = np.log10(s)
        se = np.sqrt(self.cov[0, 0] + 2 * x * self.cov[0, 1] + x * x * self.cov[1, 1])
        mid = self.intercept + self.slope * x
        inside = (s >= self.tested[0] * (1 - 1e-9)) & (s <= self.tested[1] * (1 + 1e-9))
        lo = np.where(inside, 10.0 ** (mid - self.band_factor * se), np.nan)
        hi = np.where(inside, 10.0 ** (mid + self.band_factor * se), np.nan)
        return lo, hi


def _logs(amplitude, cycles) -> tuple[np.ndarray, np.ndarray]:
    s, n = np.asarray(amplitude, dtype=float), np.asarray(cycles, dtype=float)
    if s.shape != n.shape or np.any(s <= 0) or np.any(n <= 0):
        raise ValueError("amplitudes and lives must be positive and paired")
    return np.log10(s), np.log10(n)


def fit_e739(amplitude, cycles) -> SNFit:
    """ASTM E739 on the failures: ``amplitude`` and ``cycles`` to failure."""
    from scipy import stats

    x, y = _logs(amplitude, cycles)
    k = x.size
    if k < 3 or np.ptp(x) == 0:
        raise ValueError("E739 needs at least 3 failures at 2 or more amplitudes")
    xm = x.mean()
    sxx = float(np.sum((x - xm) ** 2))
    slope = float(np.sum((x - xm) * (y - y.mean())) / sxx)
    intercept = float(y.mean() - slope * xm)
    resid = y - (intercept + slope * x)
    var = float(np.sum(resid**2) / (k - 2))
    cov = var * np.array([[1 / k + xm**2 / sxx, -xm / sxx], [-xm / sxx, 1 / sxx]])
    factor = float(np.sqrt(2 * stats.f.ppf(CONFIDENCE, 2, k - 2)))
    return SNFit("ASTM E739 (least squares, failures only)", intercept, slope, np.sqrt(var),
                 cov, factor, (float(10 ** x.min()), float(10 ** x.max())), k, 0)  # fmt: skip


def fit_mle(amplitude, cycles, failed) -> SNFit:
    """Maximum likelihood over failures and run-outs (``failed`` False: censored)."""
    from scipy import optimize, stats
    from scipy.differentiate import hessian

    x, y = _logs(amplitude, cycles)
    failed = np.asarray(failed, dtype=bool)
    if failed.sum() < 3 or np.ptp(x[failed]) == 0:
        raise ValueError("the likelihood fit needs at least 3 failures at 2 or more amplitudes")
    start = fit_e739(10 ** x[failed], 10 ** y[failed])

    def nll(p):  # p: (3, ...) for scipy.differentiate, which evaluates points at once
        a, b, log_sigma = (np.asarray(p[i])[..., np.newaxis] for i in range(3))
        z = (y - (a + b * x)) / np.exp(log_sigma)
        ll = np.where(failed, stats.norm.logpdf(z) - log_sigma, stats.norm.logsf(z))
        return -np.sum(ll, axis=-1)

    p0 = np.array([start.intercept, start.slope, np.log(max(start.sigma, 1e-3))])
    tight = {"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20_000}
    best = optimize.minimize(nll, p0, method="Nelder-Mead", options=tight)
    best = optimize.minimize(nll, best.x, method="BFGS")
    h = hessian(nll, best.x).ddf
    cov = np.linalg.inv(h)[:2, :2]
    factor = float(np.sqrt(stats.chi2.ppf(CONFIDENCE, 2)))
    a, b, log_sigma = best.x
    return SNFit("maximum likelihood (run-outs censored)", float(a), float(b),
                 float(np.exp(log_sigma)), cov, factor,
                 (float(10 ** x.min()), float(10 ** x.max())), int(failed.sum()),
                 int((~failed).sum()))  # fmt: skip
