"""``emulate``: serve the simulated bench in real time behind the hardware link."""

from __future__ import annotations

import signal
from typing import Annotated

import typer

from ..profile import InputError
from .app import EXIT_ABORTED, app, console, parse_host_port

_Profile = Annotated[str, typer.Argument(help="Profile (the bench to emulate).")]
_Listen = Annotated[
    str,
    typer.Option("--listen", help="HOST:PORT to serve on (port 0: any free port, printed)."),
]
_WatchdogPeriods = Annotated[
    int,
    typer.Option(
        "--watchdog-periods",
        min=1,
        help="Safe state after this many periods without a command.",
    ),
]
_HeartbeatPeriods = Annotated[
    int,
    typer.Option(
        "--heartbeat-periods",
        min=1,
        help="Device-executed sessions: safe state after this many periods without a heartbeat.",
    ),
]
_Loss = Annotated[
    float,
    typer.Option("--loss", min=0.0, max=1.0, help="Fault: share of sensor frames dropped."),
]
_Duplicate = Annotated[
    float,
    typer.Option("--duplicate", min=0.0, max=1.0, help="Fault: share of sensor frames sent twice."),
]
_Reorder = Annotated[
    float,
    typer.Option(
        "--reorder",
        min=0.0,
        max=1.0,
        help="Fault: share of sensor frames held back and sent after the next one.",
    ),
]
_AllowRemote = Annotated[
    bool,
    typer.Option(
        "--allow-remote",
        help="Serve on an address other than loopback (needs a key, or --insecure-no-key).",
    ),
]
_InsecureNoKey = Annotated[
    bool,
    typer.Option(
        "--insecure-no-key",
        help="With --allow-remote: serve without a key (anyone who reaches it can drive it).",
    ),
]
_DelayMs = Annotated[
    float,
    typer.Option(
        "--delay-ms",
        min=0.0,
        help="Fault: transit latency of each sensor frame (sent at the first period after).",
    ),
]
_FreezePositionAfterS = Annotated[
    float | None,
    typer.Option("--freeze-after-s", help="Fault: the position sensor stops updating."),
]
_SupplyDropAfterS = Annotated[
    float | None,
    typer.Option("--supply-drop-after-s", help="Fault: the supply falls to --supply-drop-to-pa."),
]
_SupplyDropToPa = Annotated[
    float,
    typer.Option(
        "--supply-drop-to-pa", min=0.0, help="With --supply-drop-after-s: the pressure it falls to."
    ),
]
_DisconnectAfterS = Annotated[
    float | None,
    typer.Option("--disconnect-after-s", help="Fault: the device stops answering."),
]
_StartPositionM = Annotated[
    float | None,
    typer.Option(
        "--start-position-m",
        help="Where the carriage waits for the host (default: the cycle's start).",
    ),
]
_ServePlant = Annotated[
    str | None,
    typer.Option(
        "--serve-plant",
        metavar="PATH",
        help="Serve only the simulated plant, on the Unix socket PATH, to a device's HAL "
        "(the C device of device/: docs/porting.md); no link is served.",
    ),
]


@app.command()
def emulate(
    profile: _Profile,
    listen: _Listen = "127.0.0.1:8750",
    watchdog_periods: _WatchdogPeriods = 20,
    heartbeat_periods: _HeartbeatPeriods = 100,
    loss: _Loss = 0.0,
    duplicate: _Duplicate = 0.0,
    reorder: _Reorder = 0.0,
    delay_ms: _DelayMs = 0.0,
    freeze_position_after_s: _FreezePositionAfterS = None,
    supply_drop_after_s: _SupplyDropAfterS = None,
    supply_drop_to_pa: _SupplyDropToPa = 3.0e5,
    disconnect_after_s: _DisconnectAfterS = None,
    start_position_m: _StartPositionM = None,
    allow_remote: _AllowRemote = False,
    insecure_no_key: _InsecureNoKey = False,
    serve_plant: _ServePlant = None,
) -> None:
    """Serve PROFILE's simulated bench in real time over UDP (docs/hardware-link.md).

    It serves on loopback unless --allow-remote is given. The shared key, if any, comes
    from the file named by FATIGUE_BENCH_LINK_KEY_FILE or from FATIGUE_BENCH_LINK_KEY,
    never from the command line; the host needs the same."""
    from ..campaign.inputs import load_checked
    from ..emulator.server import Emulator, EmulatorOptions
    from ..link import realtime

    prof = load_checked(profile)
    _check_start(prof, start_position_m)
    if serve_plant is not None:
        _serve_plant(prof, serve_plant, start_position_m, supply_drop_after_s, supply_drop_to_pa)
        return
    host, port, key, warning = _where_to_serve(listen, allow_remote, insecure_no_key)
    options = EmulatorOptions(
        watchdog_periods=watchdog_periods, heartbeat_periods=heartbeat_periods, loss=loss,
        duplicate=duplicate, reorder=reorder, delay_s=delay_ms / 1e3,
        freeze_position_after_s=freeze_position_after_s,
        supply_drop_after_s=supply_drop_after_s, supply_drop_to_pa=supply_drop_to_pa,
        disconnect_after_s=disconnect_after_s, start_m=start_position_m,
    )  # fmt: skip
    try:
        emu = Emulator(prof, host, port, options, key)
    except OSError as exc:
        raise InputError.single("--listen", f"cannot listen on {listen}: {exc.strerror}") from None
    console.print(f"listening on {emu.address[0]}:{emu.address[1]}", highlight=False)
    if warning:
        console.print(warning, highlight=False)
    granted = realtime.realtime_thread(realtime.DEVICE_PRIORITY)
    console.print(f"real time: {granted}, {realtime.lock_memory()}", highlight=False)
    signal.signal(signal.SIGTERM, _terminated)
    try:
        emu.serve()
    except KeyboardInterrupt:
        console.print(f"stopped; {emu.late} late commands", highlight=False)
        raise typer.Exit(EXIT_ABORTED) from None
    except _Terminated:
        console.print(f"stopped (SIGTERM); {emu.late} late commands", highlight=False)
    finally:
        emu.close()


def _serve_plant(prof, path: str, start_m, supply_drop_after_s, supply_drop_to_pa) -> None:
    """``--serve-plant``: the plant alone, to a device's HAL, until stopped."""
    from ..emulator.plant_server import PlantServer
    from ..link import realtime

    try:
        server = PlantServer(prof, path, start_m, supply_drop_after_s, supply_drop_to_pa)
    except OSError as exc:
        why = f"cannot serve on {path}: {exc.strerror}"
        raise InputError.single("--serve-plant", why) from None
    console.print(f"serving the plant on {server.path}", highlight=False)
    # the plant stands in for the bench's hardware: it answers within the device's period
    granted = realtime.realtime_thread(realtime.DEVICE_PRIORITY)
    console.print(f"real time: {granted}, {realtime.lock_memory()}", highlight=False)
    signal.signal(signal.SIGTERM, _terminated)
    try:
        server.serve()
    except (KeyboardInterrupt, _Terminated):
        console.print(f"stopped after {server.k} periods", highlight=False)
    finally:
        server.close()


class _Terminated(Exception):
    """SIGTERM: the emulator stops where it is (its bench with it), and says so."""


def _terminated(signum, frame) -> None:
    raise _Terminated


def _check_start(prof, start_position_m: float | None) -> None:
    if start_position_m is None:
        return
    plant = prof.true_bench()  # the emulator runs the plant
    low = -plant.stroke_m / 2
    high = min(plant.stroke_m / 2, plant.structure.position_m)
    if not low < start_position_m < high:
        raise InputError.single(
            "--start-position-m",
            f"{start_position_m} m is not inside the stroke, short of the structure: "
            f"valid: {low:g} < y < {high:g} m",
        )


def _where_to_serve(listen: str, allow_remote: bool, insecure_no_key: bool) -> tuple:
    """The address, the shared key (None: unkeyed) and a warning to print ('' for none);
    InputError when the address may not be served (docs/hardware-link.md, "Security")."""
    from ..emulator.server import bind_warning
    from ..link import protocol as P

    host, port = parse_host_port("--listen", listen, "127.0.0.1:5555", lowest=0)
    try:
        key = P.key_from_environment()
    except (OSError, ValueError) as exc:
        raise InputError.single("the link key", str(exc)) from None
    try:
        warning = bind_warning(host, allow_remote, key is not None, insecure_no_key)
    except ValueError as exc:
        raise InputError.single("--listen", str(exc)) from None
    return host, port, key, warning
