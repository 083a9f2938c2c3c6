"""Test vectors of the controller step, for a device that runs it (``device/``'s own
``fb_vectors`` checks them, on the host or on a board).

Each block is one profile's closed loop: the simulated plant under the Python step
(``fatigue_bench/control/step.py``) for whole cycles, every sample's state before,
sensed signals, reference row, command and state after, with the block's constants and
nominal model. A device's step must give the same command and state to the last bit.

File layout (little-endian): ``b"FBVEC1\\0\\0"``, u32 the step's layout id, u32 blocks;
per block u32 samples, u32 0, the constants, the model, then per sample the state
before, the signals, the row, the command and the state after (float64 words).

    python -m fatigue_bench.device.vectors OUT.bin [PROFILE ...]
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np

from ..campaign import assembly
from ..campaign.inputs import load_checked
from ..control.layout import R
from ..control.step import controller_step
from ..link.job import step_layout_id
from ..plant.sensors import N_MEAS
from ..sim.served import ServedPlant

MAGIC = b"FBVEC1\0\0"
#: the bundled profiles whose laws and strategies together cover the step's branches:
#: the paper's (Eq. 16, desired position), the contact strategy, the soft landing with
#: the load loop on a rigid and on a compliant structure, and a feed-forward (learning's,
#: made up here: the runner learns it from cycle to cycle), and sine load cycles with
#: their peak-valley compensation, and the release at the force's end with an in-position
#: window (brun2000-plus)
PROFILES = ("brun2000", "contact", "load-control", "specimen", "learning", "sine",
            "brun2000-plus")  # fmt: skip


def closed_loop(profile: str, cycles: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(c, p_nom, samples)`` of ``profile``'s closed loop over ``cycles`` cycles; a row
    of ``samples`` is state before, signals, row, command, state after."""
    prof = load_checked(profile)
    ctl = assembly.controller(prof)
    if ctl.learns:
        ctl.refs[:, R.u_ff] = 0.2 * np.sin(np.linspace(0.0, 20.0, len(ctl.refs)))
    plant = ServedPlant(prof, prof.references.position.start_m)
    st, meas = ctl.st.copy(), np.zeros(N_MEAS)
    rows = []
    k = 0
    for _ in range(cycles):
        for ref in ctl.refs:
            plant.sense(k, meas)
            before = st.copy()
            u = controller_step(st, meas, ref, ctl.c, ctl.p_nom)
            rows.append(np.concatenate([before, meas, ref, [u], st]))
            plant.step(u)
            k += 1
    return ctl.c, ctl.p_nom, np.array(rows)


def write(path: str | Path, profiles=PROFILES, cycles: int = 2) -> int:
    """Write the vectors of ``profiles``; how many samples."""
    total = 0
    with open(path, "wb") as f:
        f.write(MAGIC + struct.pack("<II", step_layout_id(), len(profiles)))
        for name in profiles:
            c, p_nom, samples = closed_loop(name, cycles)
            f.write(struct.pack("<II", len(samples), 0))
            for part in (c, p_nom, samples):
                f.write(np.ascontiguousarray(part, "<f8").tobytes())
            total += len(samples)
    return total


if __name__ == "__main__":
    from .. import configure_cache

    configure_cache()
    out, names = sys.argv[1], tuple(sys.argv[2:]) or PROFILES
    print(f"{write(out, names)} samples of {', '.join(names)} in {out}")
