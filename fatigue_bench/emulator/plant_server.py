"""The simulated plant served to a device's HAL on a Unix socket (``--serve-plant``).

A device in C (``device/``) drives the bench through a few HAL functions; its simulated
HAL asks this server for the sensors and hands it the valve command, one period at a
time (:mod:`fatigue_bench.device.plant_wire`). The plant is the emulator's own
(:class:`~fatigue_bench.sim.served.ServedPlant`: the profile's ``plant:``, its sensors'
noise, the specimen's ageing, the supply's fault), so the C device never computes the
physics. One device at a time; another may connect when it has gone.
"""

from __future__ import annotations

import gc
import os
import socket
from pathlib import Path

import numpy as np

from ..device.plant_wire import INFO, PLANT_WIRE, READ, REQUEST
from ..link import protocol as P
from ..plant.sensors import N_MEAS
from ..profile.schema import Profile
from ..sim.served import ServedPlant

OP_INFO, OP_READ, OP_WRITE = PLANT_WIRE["op_info"], PLANT_WIRE["op_read"], PLANT_WIRE["op_write"]


class PlantServer:
    def __init__(
        self,
        profile: Profile,
        path: str | Path,
        start_m: float | None = None,
        supply_drop_after_s: float | None = None,
        supply_drop_to_pa: float = 3.0e5,
    ):
        self.profile = profile
        start = start_m if start_m is not None else profile.references.position.start_m
        self.plant = ServedPlant(profile, start)
        self.plant.warm()
        self.dt = profile.control.sample_period_s
        self.period_us = round(self.dt * 1e6)
        self.supply_drop_after_s = supply_drop_after_s
        self.supply_drop_to_pa = supply_drop_to_pa
        self.path = str(path)
        if os.path.exists(self.path):
            os.unlink(self.path)  # a socket left by a server that died
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.sock.bind(self.path)
        self.sock.listen(1)
        self.k = 0  # periods the plant has run

    def serve(self, connections: int | None = None) -> None:
        """Serve devices one after the other (``connections``: how many; None: forever)."""
        gc.collect()
        gc.freeze()  # what is loaded stays out of the collector's walks: no pauses of ms
        served = 0
        while connections is None or served < connections:
            conn, _ = self.sock.accept()
            with conn:
                try:
                    self._serve_one(conn)
                except OSError:  # the device went away in the middle of a message
                    pass
            served += 1

    def _supply(self) -> int:
        """The supply's fault from its time on: the status bit it sets."""
        after = self.supply_drop_after_s
        if after is not None and self.k * self.dt >= after:
            self.plant.drop_supply(self.supply_drop_to_pa)
            return P.ST_SUPPLY_LOW
        return 0

    def _serve_one(self, conn: socket.socket) -> None:
        meas = np.zeros(N_MEAS)
        u_max = self.plant.bench.u_max_v
        while True:
            data = conn.recv(64)
            if len(data) != REQUEST.size:
                return  # the device has gone (or speaks another protocol)
            op, count, k, u = REQUEST.unpack(data)
            if op == OP_WRITE:
                u = min(max(u, -u_max), u_max) if u == u else 0.0
                for _ in range(count):
                    self._supply()
                    self.plant.step(u)
                    self.k += 1
            if op in (OP_READ, OP_WRITE):  # a WRITE is answered with the next sample
                status = self._supply()
                self.plant.sense(self.k, meas)
                conn.send(READ.pack(status, 0, *meas))
            if op == OP_INFO:
                conn.send(INFO.pack(self.period_us, 0, u_max))
            elif op not in (OP_READ, OP_WRITE):
                return

    def close(self) -> None:
        self.sock.close()
        if os.path.exists(self.path):
            os.unlink(self.path)
