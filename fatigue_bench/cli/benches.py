"""``--plant``: which bench a run drives (the simulated one, a link, or a lab's plug-in)."""

from __future__ import annotations

from ..profile import InputError
from .app import parse_host_port


def bench_factory(plant: str):
    """``profile -> bench backend`` for a ``--plant`` value (InputError if it is wrong)."""
    if plant == "simulated":
        from ..sim.simulated import SimulatedBench

        return SimulatedBench
    if plant.startswith("udp://"):
        address, _, query = plant.partition("?")
        host, port = parse_host_port("--plant", address, "udp://127.0.0.1:5555", "udp://")
        if query == "executes=device":  # the device runs the controller step
            from ..link.device_host import DeviceExecutedBench as Linked
        elif not query or query == "executes=host":
            from ..link.host import LinkedBench as Linked
        else:
            raise InputError.single(
                "--plant",
                f"'{plant}': '?{query}' is not an option of a link: valid: ?executes=host "
                "(the default: the host runs the controller step every sample) or "
                "?executes=device (the device does, from jobs sent ahead)",
            )
        return lambda prof: Linked(prof, host, port)
    from ..campaign.backend import plugin_factory

    name, _, argument = plant.partition(":")
    return plugin_factory(name, argument)
