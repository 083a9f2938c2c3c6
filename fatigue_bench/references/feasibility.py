"""Can the bench follow the cycle's moves at all? The valve opening exact tracking needs.

Each move of the cycle (forward, backward) starts at rest, held as a controlled bench
waits (no net pneumatic force), given ``PREVIEW_S`` to preload the breakaway, and the
plant is run backwards along it (:func:`fatigue_bench.plant.inverse.opening_along`):
the largest opening any controller would need to follow the move exactly, against the
valve's full opening. Beyond it, the valve saturates whatever the design; a feedback law
needs some headroom besides, so a move that needs most of the valve is named too.

What a check knows of the bench is a card (the profile's ``bench:``, or what an
identification found): it speaks for the plant only as far as the card is true.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant.inverse import opening_along
from ..plant.params import X_PN, X_PP, BenchParams
from ..plant.simulate import held_state
from .config import CycleConfig
from .cycle import CycleReference, build_cycle

#: the rest each move is given before it starts: the preview a controller has of its
#: reference, in which it preloads static friction for the breakaway
PREVIEW_S = 0.1
#: a move that needs more than this share of the full opening leaves a feedback law little
TIGHT = 0.8


@dataclass(frozen=True)
class Feasibility:
    """The largest valve opening the cycle's moves need (V, its magnitude), where, and the
    valve's full opening."""

    u_needed_v: float
    u_max_v: float
    move: str
    t_s: float

    @property
    def follows(self) -> bool:
        return self.u_needed_v <= self.u_max_v

    @property
    def share(self) -> float:
        return self.u_needed_v / self.u_max_v

    def to_dict(self) -> dict:
        return {"u_needed_v": self.u_needed_v, "u_max_v": self.u_max_v, "move": self.move,
                "t_s": self.t_s, "follows": self.follows, "text": self.text()}  # fmt: skip

    def text(self) -> str:
        at = (f"{self.u_needed_v:.2f} V of valve opening ({self.share:.0%} of u_max "
              f"{self.u_max_v:g} V)")  # fmt: skip
        where = f"in the {self.move} move at t = {self.t_s:.3f} s"
        if not self.follows:
            return (
                f"the valve cannot follow the moves: following them exactly takes {at} {where}; "
                "it saturates whatever the design (lower references.position.v_max_m_s or "
                "a_max_m_s2, or a larger valve)"
            )
        head = f"following the moves exactly takes at most {at} {where}"
        if self.share > TIGHT:
            return head + ": a feedback law has little headroom left, expect saturation"
        return head


def move_feasibility(ref: CycleReference, bp: BenchParams) -> Feasibility:
    """The opening the cycle's moves need on the card ``bp``."""
    p = bp.to_array()
    worst = (-1.0, "forward", 0.0)
    lead = int(round(PREVIEW_S / ref.dt))
    for name, (k0, k1) in (("forward", ref.k_forward), ("backward", ref.k_backward)):
        k1 = min(k1 + 1, ref.n - 1)
        y, v, a = (np.concatenate([np.full(lead, x[k0]), x[k0 : k1 + 1]])
                   for x in (ref.y_d, ref.v_d, ref.a_d))  # fmt: skip
        x0 = held_state(bp, float(y[0]))
        u, pp, pn = np.empty(y.size), np.empty(y.size), np.empty(y.size)
        opening_along(y, v, a, p, x0[X_PP], x0[X_PN], ref.dt, u, pp, pn)
        i = int(np.argmax(np.abs(u)))
        if abs(u[i]) > worst[0]:
            worst = (float(abs(u[i])), name, float(ref.t[k0] + (i - lead) * ref.dt))
    return Feasibility(worst[0], bp.u_max_v, worst[1], worst[2])


def cycle_feasibility(cfg: CycleConfig, bp: BenchParams) -> Feasibility:
    """:func:`move_feasibility` of the cycle ``cfg`` on the card ``bp``."""
    return move_feasibility(build_cycle(cfg, bp), bp)
