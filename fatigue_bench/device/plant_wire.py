"""The messages between a device and the simulated plant it drives through its HAL.

``fatigue-bench emulate PROFILE --serve-plant PATH`` serves the profile's plant on a
Unix socket (``SOCK_SEQPACKET``: whole messages, in order, and the end of the peer
seen). The C device's simulated HAL (``device/src/hal_sim.c``) is its client. Every
request is 24 bytes, ``u32 op, u32 count, u64 k, f64 u``:

* ``INFO``: the bench's sample period and valve range; answered ``u32 period_us, u32 0,
  f64 u_max``.
* ``READ``: the sensors at sample ``k``; answered ``u32 status, u32 0, f64 y, p_P, p_N,
  load`` (status: the supply-low bit when the supply has dropped).
* ``WRITE``: ``count`` periods of the plant under the valve command ``u``; answered at
  once like a READ, with the sensors of the sample it leads to, so that the next sample
  waits in the device's socket when its period starts.

The physics stays in one home: the device never computes it.
"""

from __future__ import annotations

import struct

PLANT_WIRE = {
    "op_info": 0,
    "op_read": 1,
    "op_write": 2,
    "request_size": 24,
    "info_size": 16,
    "read_size": 40,
}
REQUEST = struct.Struct("<IIQd")
INFO = struct.Struct("<IId")
READ = struct.Struct("<IIdddd")
assert REQUEST.size == PLANT_WIRE["request_size"]
assert INFO.size == PLANT_WIRE["info_size"] and READ.size == PLANT_WIRE["read_size"]
