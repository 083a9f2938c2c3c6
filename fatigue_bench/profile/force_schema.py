"""The force phase: the paper's ramp-plateau, and on it a constant-amplitude load (sine,
triangle or square load cycles between the plateau, the peak, and a valley) or a block
programme (blocks of such load cycles, each at its own peak and valley, repeated), with
peak-valley compensation.

The force phase is then: the wait, the ramp up to the plateau, the hold there, the load
cycles (each from the peak down to the valley and back), the ramp down. The peak is the
plateau (``references.force.plateau_n``): one number says it; the valley is given by one
of ``min_n``, ``r_ratio`` or ``amplitude_n`` (or ``mean_n`` with ``amplitude_n``, whose
peak must then be the plateau). A block programme states each block's peak (``max_n``,
or ``mean_n`` + ``amplitude_n``) and valley the same ways; the plateau is its first
block's peak, and a block's load cycle runs from the peak before it down to the block's
valley and up to the block's peak.
"""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from .fields import Section, _f

#: the most blocks a programme holds (the controller's constants hold each block's levels)
MAX_BLOCKS = 8
#: the most turning points of a history one approach runs (the constants hold them)
MAX_APPROACH_POINTS = 64


def _valley(m, peak_n: float) -> float:
    """The valley (N above the baseline) said by ``m``'s one of ``min_n``, ``r_ratio``,
    ``amplitude_n``, of load cycles peaking at ``peak_n``."""
    if m.min_n is not None:
        return m.min_n
    if m.r_ratio is not None:
        return m.r_ratio * peak_n
    return peak_n - 2.0 * m.amplitude_n


def _one_valley_given(m, peak_where: str) -> None:
    given = [k for k in ("min_n", "r_ratio", "amplitude_n") if getattr(m, k) is not None]
    if m.mean_n is not None and m.amplitude_n is None:
        raise ValueError("mean_n needs amplitude_n (the peak is mean_n + amplitude_n)")
    if len(given) != 1:
        raise ValueError(
            f"give the valley one way: min_n, r_ratio or amplitude_n (the peak is "
            f"{peak_where}); given: {', '.join(given) or 'none'} "
            "(one inherited through extends is taken out with null: r_ratio: null)"
        )


class Compensation(Section):
    """Peak-valley compensation: after each cycle, the command's peak and valley of each
    load cycle move by ``gain`` of what the measured ones missed their targets by."""

    enabled: bool = _f(True, "Adapt the commanded peaks and valleys to the measured ones")
    gain: float = _f(0.6, "Share of a miss corrected each cycle", gt=0, le=1)
    limit_pct: float = _f(
        20.0, "The most the command may move from its target, in % of the load range", gt=0,
        le=100,
    )  # fmt: skip
    settle_cycles: int = _f(
        4, "Load cycles each block's run is given to settle before peak_settled_err_pct and "
        "valley_settled_err_pct judge its peaks and valleys", ge=0, le=1_000_000,
    )  # fmt: skip


class Levels(Section):
    """The ways a lab says a valley (and, with ``mean_n``, the peak)."""

    min_n: float | None = _f(None, "The valley (N above the baseline), or give r_ratio or "
                             "amplitude_n", ge=-1e6, le=1e6)  # fmt: skip
    r_ratio: float | None = _f(None, "Valley / peak", ge=-1, lt=1)
    amplitude_n: float | None = _f(None, "(peak - valley) / 2 (N)", gt=0, le=1e6)
    mean_n: float | None = _f(None, "(peak + valley) / 2 (N), with amplitude_n", ge=-1e6,
                              le=1e6)  # fmt: skip


class Block(Levels):
    """A block of a programme: ``cycles`` load cycles at one peak and one valley."""

    cycles: int = _f(..., "Load cycles of the block", ge=1, le=1_000_000)
    max_n: float | None = _f(None, "The block's peak (N above the baseline), or give mean_n "
                             "and amplitude_n", gt=0, le=1e6)  # fmt: skip

    @model_validator(mode="after")
    def _levels(self):
        if (self.max_n is None) == (self.mean_n is None):
            raise ValueError("give the block's peak one way: max_n, or mean_n with "
                             "amplitude_n")  # fmt: skip
        if self.mean_n is not None:
            if self.min_n is not None or self.r_ratio is not None:
                raise ValueError("with mean_n and amplitude_n the valley is said: take out "
                                 "min_n and r_ratio")  # fmt: skip
        else:
            _one_valley_given(self, "max_n")
        if not 0.0 <= self.valley_n() < self.peak_n():
            raise ValueError(f"the block's valley ({self.valley_n():g} N) must lie from 0 N "
                             f"(the bench pushes: below it the carriage leaves the "
                             f"structure) to below its peak ({self.peak_n():g} N)")  # fmt: skip
        return self

    def peak_n(self) -> float:
        return self.max_n if self.max_n is not None else self.mean_n + self.amplitude_n

    def valley_n(self) -> float:
        return _valley(self, self.peak_n())


class History(Section):
    """A variable-amplitude history: its turning points run in order, ``per_approach`` of
    them each approach (a loop: after the last, the first again), each half load cycle
    from one to the next taking ``1 / (2 frequency_hz)`` in the waveform's shape."""

    file: str | None = _f(
        None, "CSV of the history, relative to the profile: a column load_n of turning "
        "points, or t_s,load_n of a time series (kind)")  # fmt: skip
    kind: Literal["turning-points", "time-series"] = _f(
        "turning-points", "turning-points: every row a peak or a valley; time-series: "
        "sampled loads, reduced to their reversals")  # fmt: skip
    classes: int = _f(
        200, "A time series' load classes for its reversals (fatpack): a swing smaller "
        "than one class is not a reversal", ge=2, le=100_000)  # fmt: skip
    per_approach: int = _f(20, f"Turning points each approach runs (even, at most "
                           f"{MAX_APPROACH_POINTS})", ge=2, le=MAX_APPROACH_POINTS)  # fmt: skip
    damage_exponent: float = _f(
        5.0, "The S-N exponent m the measured load's rainflow damage is compared with the "
        "commanded history's at", gt=0, le=30)  # fmt: skip
    points_n: list[float] | None = _f(None, "The turning points (N above the baseline), from "
                                      "a valley: read from file, or stated")  # fmt: skip
    sha256: str | None = _f(None, "The SHA-256 of the file the points were read from")

    @model_validator(mode="after")
    def _points(self):
        if self.per_approach % 2:
            raise ValueError(f"per_approach ({self.per_approach}) must be even: each approach "
                             "runs from a valley to a peak, load cycle by load cycle")  # fmt: skip
        if self.points_n is None:
            raise ValueError("give the history: file (a CSV, relative to the profile that "
                             "states it: read when the profile is loaded) or points_n")  # fmt: skip
        p = self.points_n
        turns = [(b - a) * (c - b) < 0 for a, b, c in
                 zip([p[-1], *p[:-1]], p, [*p[1:], p[0]], strict=True)] if p else []  # fmt: skip
        if len(p) < 2 or len(p) % 2 or any(x < 0 for x in p) or not all(turns):
            raise ValueError("points_n must be turning points that alternate around the loop "
                             "from a valley, even in number, from 0 N (a file is reduced to "
                             "them when read)")  # fmt: skip
        return self

    def segment(self, approach: int) -> list[float]:
        """The turning points approach ``approach`` (0, 1, ...) runs."""
        p, k = self.points_n, self.per_approach
        return [p[(approach * k + i) % len(p)] for i in range(k)]

    def approaches(self) -> int:
        """Approaches until the whole history has run once."""
        return -(-len(self.points_n) // self.per_approach)


class Waveform(Levels):
    """Load cycles at the plateau after the hold: constant amplitude, ``cycles`` of them each
    approach, or a block programme (``blocks``, run ``repeat`` times)."""

    shape: Literal["sine", "triangle", "square"] = _f("sine", "The load cycle's shape")
    frequency_hz: float = _f(..., "Load cycles per second", gt=0, le=200)
    cycles: int | None = _f(None, "Load cycles per approach (per campaign cycle); with blocks, "
                            "each block says its own", ge=1, le=1_000_000)  # fmt: skip
    edge_s: float | None = _f(None, "A square's edges: the time from one level to the other",
                              gt=0, le=10)  # fmt: skip
    blocks: list[Block] | None = _f(
        None, f"A block programme: up to {MAX_BLOCKS} blocks of load cycles, each at its own "
        "peak and valley, in this order (instead of cycles and one valley)", min_length=1,
        max_length=MAX_BLOCKS,
    )  # fmt: skip
    repeat: int = _f(1, "With blocks: how many times the programme runs each approach", ge=1,
                     le=100_000)  # fmt: skip
    history: History | None = _f(None, "A variable-amplitude history (instead of cycles or "
                                 "blocks)")  # fmt: skip
    compensation: Compensation = Compensation()

    @model_validator(mode="after")
    def _one_valley(self):
        if self.history is not None:
            said = [k for k in ("cycles", "blocks", "min_n", "r_ratio", "amplitude_n", "mean_n")
                    if getattr(self, k) is not None]  # fmt: skip
            if said:
                raise ValueError(f"a history says its own loads: take out {', '.join(said)} "
                                 f"(null, if inherited through extends)")  # fmt: skip
        elif self.blocks is None:
            if self.cycles is None:
                raise ValueError("give the load cycles per approach (cycles), or a block "
                                 "programme (blocks)")  # fmt: skip
            if self.repeat != 1:
                raise ValueError("repeat is a block programme's: give blocks, or drop repeat")
            _one_valley_given(self, "the plateau, references.force.plateau_n")
        else:
            said = [k for k in ("cycles", "min_n", "r_ratio", "amplitude_n", "mean_n")
                    if getattr(self, k) is not None]  # fmt: skip
            if said:
                raise ValueError(f"with blocks, each block says its own cycles, peak and "
                                 f"valley: take out {', '.join(said)} (null, if inherited "
                                 f"through extends)")  # fmt: skip
        if self.shape == "square" and self.edge_s is None:
            raise ValueError("a square load needs edge_s, the time of its edges")
        if self.edge_s is not None and self.edge_s > 0.5 / self.frequency_hz:
            raise ValueError(f"edge_s ({self.edge_s:g} s) is longer than half a load cycle "
                             f"({0.5 / self.frequency_hz:g} s)")  # fmt: skip
        return self

    def valley_n(self, peak_n: float) -> float:
        """The valley (N above the baseline) of constant-amplitude load cycles peaking at
        ``peak_n`` (a block programme's: its first block's)."""
        if self.blocks is not None:
            return self.blocks[0].valley_n()
        return _valley(self, peak_n)

    def levels(self, plateau_n: float) -> list[tuple[int, float, float]]:
        """``(cycles, peak, valley)`` of each block, in N above the baseline (constant
        amplitude: one block at the plateau)."""
        if self.blocks is None:
            return [(self.cycles, plateau_n, _valley(self, plateau_n))]
        return [(b.cycles, b.peak_n(), b.valley_n()) for b in self.blocks]

    def total_cycles(self) -> int:
        """The load cycles of one approach (a programme's blocks, repeated; half a
        history's turning points)."""
        if self.history is not None:
            return self.history.per_approach // 2
        if self.blocks is None:
            return self.cycles
        return self.repeat * sum(b.cycles for b in self.blocks)

    def duration_s(self) -> float:
        return self.total_cycles() / self.frequency_hz

    def programme_text(self) -> str:
        """A block programme said in a line ("2 blocks, 5 at 250-25 N, 5 at 150-15 N, run 3
        times"), a history likewise, or "" at constant amplitude."""
        h = self.history
        if h is not None:
            p = h.points_n
            return (f"a variable-amplitude history of {len(p)} turning points ({min(p):g}-"
                    f"{max(p):g} N), {h.per_approach} per approach")  # fmt: skip
        if self.blocks is None:
            return ""
        said = ", ".join(f"{n} at {p:g}-{v:g} N" for n, p, v in self.levels(0.0))
        times = f", run {self.repeat} times" if self.repeat > 1 else ""
        return f"a programme of {len(self.blocks)} blocks ({said}){times}"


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
        if w.history is not None:
            top = max(w.history.points_n)
            if self.plateau_n < top:
                raise ValueError(f"a history holds at the plateau before its first valley: "
                                 f"plateau_n ({self.plateau_n:g} N) must be at least the "
                                 f"history's largest load, {top:g} N")  # fmt: skip
            return self
        if w.mean_n is not None and abs(w.mean_n + w.amplitude_n - self.plateau_n) > 1e-9:
            raise ValueError(f"the waveform's peak, mean_n + amplitude_n = "
                             f"{w.mean_n + w.amplitude_n:g} N, is the plateau: set plateau_n "
                             f"to it (it is {self.plateau_n:g} N)")  # fmt: skip
        if w.blocks is not None:
            first = w.blocks[0].peak_n()
            if abs(first - self.plateau_n) > 1e-9:
                raise ValueError(f"a block programme starts at its first block's peak "
                                 f"({first:g} N): set plateau_n to it (it is "
                                 f"{self.plateau_n:g} N)")  # fmt: skip
            return self
        valley = w.valley_n(self.plateau_n)
        if not 0.0 <= valley < self.plateau_n:
            raise ValueError(f"the waveform's valley ({valley:g} N) must lie from 0 N (the "
                             f"bench pushes: below it the carriage leaves the structure) to "
                             f"below the plateau ({self.plateau_n:g} N)")  # fmt: skip
        return self
