"""``--plant``: which bench a run drives (the simulated one, a link, or a lab's plug-in)."""

from __future__ import annotations

from .app import parse_host_port


def bench_factory(plant: str):
    """``profile -> bench backend`` for a ``--plant`` value (InputError if it is wrong)."""
    if plant == "simulated":
        from ..campaign.simulated import SimulatedBench

        return SimulatedBench
    if plant.startswith("udp://"):
        from ..link.host import LinkedBench

        host, port = parse_host_port("--plant", plant, "udp://127.0.0.1:5555", "udp://")
        return lambda prof: LinkedBench(prof, host, port)
    from ..campaign.backend import plugin_factory

    name, _, argument = plant.partition(":")
    return plugin_factory(name, argument)
