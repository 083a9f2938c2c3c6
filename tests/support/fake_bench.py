"""A minimal bench backend written for the tests: a plug-in's view of the contract.

No plant and no controller step: every cycle, the carriage follows the reference
exactly and presses a specimen whose stiffness falls by ``loss`` per cycle. The load
cell reads the desired force through that spring, the position the deflection it
causes, and the acting law reports a constant feedback (what learning would move into
the feed-forward). What the runner makes of that is the same as for any bench.
"""

from __future__ import annotations

import numpy as np

from fatigue_bench.campaign.backend import Bench
from fatigue_bench.control.layout import R
from fatigue_bench.control.record import K, clear_truth

FEEDBACK_V = 0.25


class FakeBench(Bench):
    kind = "fake"
    knows_truth = False

    def __init__(self, profile, k0_n_m: float = 2.0e5, loss: float = 0.0):
        self.profile = profile
        self.k0, self.loss = k0_n_m, loss
        self.cycles_run: list[int] = []
        self.u_ff_seen: list[float] = []

    def run_cycle(self, cycle, controller, record):
        refs, ref = controller.refs, controller.reference
        k = self.k0 * (1.0 - self.loss) ** (cycle - 1)
        y_s = self.profile.bench.structure.position_m
        force = refs[:, R.want_force] > 0.5
        f = refs[:, R.f_d] - ref.base_n
        y = np.where(force, y_s + f / k, refs[:, R.y_d])
        clear_truth(record)
        record[:, K.y_meas_m] = y
        record[:, K.p_p_meas_pa] = record[:, K.p_n_meas_pa] = 4e5
        record[:, K.load_meas_n] = np.where(force, refs[:, R.f_d], 0.0)
        record[:, K.force_est_n] = record[:, K.f_ref_n] = refs[:, R.f_d]
        record[:, K.mode] = force.astype(float)
        record[:, K.u_v] = record[:, K.u_law_v] = 1.0
        record[:, K.u_feedback_v] = FEEDBACK_V
        record[:, K.v_est_m_s] = np.gradient(y, ref.dt)
        record[:, K.unknown_force_est_n] = record[:, K.u_offset_v] = 0.0
        self.cycles_run.append(cycle)
        self.u_ff_seen.append(float(np.abs(refs[:, R.u_ff]).max()))
        return {"jitter_p50_us": 1.0}
