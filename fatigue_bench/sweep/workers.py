"""Where a sweep's variants run: this machine's processes or a dask cluster, the costliest
first, so that no worker is left idle at the end while another runs a long variant.

A variant's cost is guessed from its profile before it runs (:func:`expected_cycles`):
its planned cycles, or the life its specimen's damage law gives at its plateau when that
is shorter (an S-N study's top level fails within tens of cycles, its run-outs go the
whole count). The guess only orders the work; no result depends on it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from .. import children
from ..plant.specimen import cycles_to_failure
from ..profile.errors import InputError
from .values import dotted


def _value(base: dict, params: dict, key: str):
    """A dotted profile key of a variant: its own value, else the base profile's."""
    return params[key] if key in params else dotted(base, key, None)


def expected_cycles(base: dict, cycles: int, params: dict) -> float:
    """The cycles a variant may be expected to run: ``cycles``, or fewer when its specimen's
    damage law fails it sooner at the plateau (in approaches: a waveform's load cycles
    each count). A variant of another bundled profile (a ``profile`` arm) is taken at its
    planned count."""
    if "profile" in params:
        return float(cycles)
    law = _value(base, params, "bench.structure.damage") or {}
    damage = {k: _value(base, params, f"bench.structure.damage.{k}") for k in law}
    peak = _value(base, params, "references.force.plateau_n")
    specimen = _value(base, params, "bench.structure.kind") == "specimen"
    if not (specimen and damage.get("enabled") and peak and float(peak) > 0):
        return float(cycles)
    life = cycles_to_failure(float(peak), float(damage["reference_force_n"]),
                             float(damage["reference_cycles"]), float(damage["exponent"]),
                             1.0 - float(damage["failure_stiffness_ratio"]))  # fmt: skip
    wave = _value(base, params, "references.force.waveform") or {}
    blocks = wave.get("blocks") or []
    per_approach = float(wave.get("cycles") or 1) if not blocks else float(
        int(wave.get("repeat") or 1) * sum(int(b.get("cycles", 1)) for b in blocks))
    return float(min(cycles, life / per_approach + 1.0))


def _ranked(costs: list[float]) -> list[int]:
    """Each variant's rank, 0 for the cheapest: dask's schedulers run the highest first."""
    order = sorted(range(len(costs)), key=lambda i: (costs[i], -i))
    ranks = [0] * len(costs)
    for rank, i in enumerate(order):
        ranks[i] = rank
    return ranks


def on_processes(run: Callable, args: list[tuple], costs: list[float], n_workers: int,
                 notify: Callable[[dict], None]) -> list[dict]:  # fmt: skip
    """Run ``run(*a)`` for every ``a`` on dask's process scheduler on this machine, the
    costliest first; SIGINT or SIGTERM is passed on to the workers (each ends its variant
    after the cycle in progress).

    Among tasks ready at once, dask's local scheduler runs the one of the highest key
    first (its order breaks ties by key: ``tests/test_sweep.py`` holds it to that), so a
    variant's key is its rank by cost."""
    import dask
    from dask.callbacks import Callback

    width = len(str(len(args)))
    tasks = [dask.delayed(run, pure=False)(*a, dask_key_name=f"variant-{rank:0{width}d}")
             for a, rank in zip(args, _ranked(costs), strict=True)]  # fmt: skip
    keys = {t.key for t in tasks}

    def posttask(key, result, dsk, state, worker_id):
        if key in keys:
            notify(result)

    # one variant a chunk: each is a long task (dask batches 6 by default); on Linux the
    # workers fork from this process, so they start with the package already imported
    context = "fork" if sys.platform.startswith("linux") else "spawn"
    config = dask.config.set({"multiprocessing.context": context})
    with children.forwarding_stops(), config, Callback(posttask=posttask):
        return list(
            dask.compute(
                *tasks,
                scheduler="processes",
                num_workers=n_workers,
                chunksize=1,
                initializer=children.start_worker,
            )
        )


def on_cluster(run: Callable, args: list[tuple], costs: list[float], scheduler: str,
               notify: Callable[[dict], None]) -> list[dict]:  # fmt: skip
    """Run ``run(*a)`` for every ``a`` on a dask.distributed cluster, the costliest first
    (a higher priority runs sooner); Ctrl-C or SIGTERM cancels what has not begun (what a
    worker has begun, it finishes)."""
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="10s")
    except OSError as exc:
        raise InputError.single(
            "--scheduler",
            f"no dask scheduler answers at {scheduler} ({exc}); start one with "
            "'dask scheduler' and workers with "
            "'dask worker ADDRESS --preload fatigue_bench._cache'",
        ) from None

    with children.sigterm_as_interrupt(), client:
        futures = [client.submit(run, *a, pure=False, priority=rank)
                   for a, rank in zip(args, _ranked(costs), strict=True)]  # fmt: skip
        try:
            for future in as_completed(futures):
                notify(future.result())
        except KeyboardInterrupt:
            client.cancel(futures)
            raise
        return client.gather(futures)
