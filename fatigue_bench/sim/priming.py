"""Learning primed on the design model, before the bench moves.

With ``control.learning.prime_cycles`` the controller's learnt feed-forward starts from
what that many cycles on its own model taught: the profile's ``bench:`` simulated (never
its ``plant:``), the sensors without their noise, the same references and laws. This is
offline work on the card the controller is designed on, as a feed-forward computed from
the model would be: nothing of the bench under test is seen. The first cycle on the
bench then starts from a feed-forward close to the one the learning converges to, where
without priming it starts from zero and is the worst cycle of the run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..profile.schema import Profile

if TYPE_CHECKING:
    from ..control.controller import Controller

#: the sensors' noise the model runs without (the encoder's resolution is kept)
NOISE_KEYS = ("bench.sensors.position_noise_m", "bench.sensors.pressure_noise_pa",
              "bench.sensors.load_cell_noise_n")  # fmt: skip


def design_model(profile: Profile) -> Profile:
    """The profile the priming runs: its card as the plant, noise-free sensors, no
    priming of its own."""
    from ..campaign.inputs import apply_checked

    model = profile.model_copy(update={"plant": None})
    keys = {k: 0.0 for k in NOISE_KEYS}
    keys["control.learning.prime_cycles"] = 0
    return apply_checked(model, keys, "priming")


def prime(profile: Profile, ctl: Controller) -> None:
    """Learn ``control.learning.prime_cycles`` cycles on the design model, simulated,
    into ``ctl``'s feed-forward (nothing without learning or priming)."""
    n = profile.control.learning.prime_cycles
    if not ctl.learns or n == 0:
        return
    from ..campaign.loop import CycleLoop
    from ..control.layout import R
    from .simulated import SimulatedBench

    model = design_model(profile)
    loop = CycleLoop(model, SimulatedBench(model), type(ctl)(ctl.config, ctl.bench))
    for k in range(1, n + 1):
        loop.run_cycle(k)
    ctl.refs[:, R.u_ff] = loop.controller.refs[:, R.u_ff]
