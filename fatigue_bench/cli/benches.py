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
    from ..campaign.backend import GROUP, plugin_factory
    from ..drive.sampleio import GROUP as DRIVERS
    from ..drive.sampleio import driver_factory, installed

    name, _, argument = plant.partition(":")
    make = driver_factory(name)
    if make is not None:  # a lab's sample-level driver, run by the driver tier's loop
        from ..campaign.backend import BenchUnavailable
        from ..drive.loop import DriverBench

        def bench(prof):
            try:
                driver = make(argument)
            except Exception as exc:  # a lab's code: whatever it raises, said in a sentence
                raise BenchUnavailable(
                    f"the driver '{name}' could not be made from '{argument}': {exc}"
                ) from None
            return DriverBench(prof, driver, name)

        return bench
    try:
        return plugin_factory(name, argument)
    except InputError:
        from ..campaign.backend import installed_plants

        plants = ", ".join(installed_plants()) or "none"
        drivers = ", ".join(installed()) or "none"
        raise InputError.single(
            "--plant",
            f"'{name}' is not simulated, udp://HOST:PORT, an installed bench plug-in "
            f"(entry points '{GROUP}': {plants}) or an installed driver (entry points "
            f"'{DRIVERS}': {drivers})",
        ) from None
