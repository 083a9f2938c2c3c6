"""The force phase: the paper's ramp-plateau, and on it a constant-amplitude load (sine,
triangle or square load cycles between the plateau, the peak, and a valley) with
peak-valley compensation.

The force phase is then: the wait, the ramp up to the plateau, the hold there, the load
cycles (each from the peak down to the valley and back), the ramp down. The peak is the
plateau (``references.force.plateau_n``): one number says it; the valley is given by one
of ``min_n``, ``r_ratio`` or ``amplitude_n`` (or ``mean_n`` with ``amplitude_n``, whose
peak must then be the plateau).
"""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from .fields import Section, _f


class Compensation(Section):
    """Peak-valley compensation: after each cycle, the command's peak and valley of each
    load cycle move by ``gain`` of what the measured ones missed their targets by."""

    enabled: bool = _f(True, "Adapt the commanded peaks and valleys to the measured ones")
    gain: float = _f(0.6, "Share of a miss corrected each cycle", gt=0, le=1)
    limit_pct: float = _f(
        20.0, "The most the command may move from its target, in % of the load range", gt=0,
        le=100,
    )  # fmt: skip


class Waveform(Section):
    """Constant-amplitude load cycles at the plateau, ``cycles`` of them each approach."""

    shape: Literal["sine", "triangle", "square"] = _f("sine", "The load cycle's shape")
    frequency_hz: float = _f(..., "Load cycles per second", gt=0, le=200)
    cycles: int = _f(..., "Load cycles per approach (per campaign cycle)", ge=1, le=1_000_000)
    min_n: float | None = _f(None, "The valley (N above the baseline), or give r_ratio or "
                             "amplitude_n", ge=-1e6, le=1e6)  # fmt: skip
    r_ratio: float | None = _f(None, "Valley / peak (the peak: the plateau)", ge=-1, lt=1)
    amplitude_n: float | None = _f(None, "(peak - valley) / 2 (N)", gt=0, le=1e6)
    mean_n: float | None = _f(None, "(peak + valley) / 2 (N), with amplitude_n", ge=-1e6,
                              le=1e6)  # fmt: skip
    edge_s: float | None = _f(None, "A square's edges: the time from one level to the other",
                              gt=0, le=10)  # fmt: skip
    compensation: Compensation = Compensation()

    @model_validator(mode="after")
    def _one_valley(self):
        given = [k for k in ("min_n", "r_ratio", "amplitude_n") if getattr(self, k) is not None]
        if self.mean_n is not None and self.amplitude_n is None:
            raise ValueError("mean_n needs amplitude_n (the peak is mean_n + amplitude_n)")
        if len(given) != 1:
            raise ValueError(
                "give the valley one way: min_n, r_ratio or amplitude_n (the peak is the "
                f"plateau, references.force.plateau_n); given: {', '.join(given) or 'none'} "
                "(one inherited through extends is taken out with null: r_ratio: null)"
            )
        if self.shape == "square" and self.edge_s is None:
            raise ValueError("a square load needs edge_s, the time of its edges")
        if self.edge_s is not None and self.edge_s > 0.5 / self.frequency_hz:
            raise ValueError(f"edge_s ({self.edge_s:g} s) is longer than half a load cycle "
                             f"({0.5 / self.frequency_hz:g} s)")  # fmt: skip
        return self

    def valley_n(self, peak_n: float) -> float:
        """The valley (N above the baseline) of load cycles peaking at ``peak_n``."""
        if self.min_n is not None:
            return self.min_n
        if self.r_ratio is not None:
            return self.r_ratio * peak_n
        return peak_n - 2.0 * self.amplitude_n

    def duration_s(self) -> float:
        return self.cycles / self.frequency_hz


class ForceReference(Section):
    """The force profile applied after the switch to force control."""

    wait_s: float = _f(0.4, "Hold the baseline force after the switch", ge=0, le=3600)
    ramp_up_s: float = _f(0.5, "Linear ramp from the baseline to the plateau", gt=0, le=3600)
    hold_s: float = _f(0.5, "Plateau duration", ge=0, le=3600)
    ramp_down_s: float = _f(0.5, "Linear ramp back to the baseline", gt=0, le=3600)
    plateau_n: float = _f(250.0, "Plateau force above the atmospheric-force baseline (with a "
                          "waveform: its peak)", gt=0, le=1e6)  # fmt: skip
    waveform: Waveform | None = _f(None, "Load cycles at the plateau after the hold (or none)")

    @model_validator(mode="after")
    def _waveform_within_plateau(self):
        w = self.waveform
        if w is None:
            return self
        if w.mean_n is not None and abs(w.mean_n + w.amplitude_n - self.plateau_n) > 1e-9:
            raise ValueError(f"the waveform's peak, mean_n + amplitude_n = "
                             f"{w.mean_n + w.amplitude_n:g} N, is the plateau: set plateau_n "
                             f"to it (it is {self.plateau_n:g} N)")  # fmt: skip
        valley = w.valley_n(self.plateau_n)
        if not 0.0 <= valley < self.plateau_n:
            raise ValueError(f"the waveform's valley ({valley:g} N) must lie from 0 N (the "
                             f"bench pushes: below it the carriage leaves the structure) to "
                             f"below the plateau ({self.plateau_n:g} N)")  # fmt: skip
        return self
