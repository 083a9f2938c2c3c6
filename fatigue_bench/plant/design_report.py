"""The numbers ``fatigue-bench design`` prints, as one plain dictionary (also its JSON)."""

from __future__ import annotations

import numpy as np

from ..profile.schema import Profile
from .linear import force_point, position_model
from .params import BenchParams
from .sensors import SensorParams


def design_report(profile: Profile) -> dict:
    bp = BenchParams.from_bench(profile.bench)
    y0 = profile.control.position.design_position_m
    model = position_model(bp, y0, 0.0)
    plateau = profile.references.force.plateau_n
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    points = [force_point(bp, f).__dict__ for f in base + np.linspace(0.0, plateau, 5)]
    rep = {"design_position_m": y0}
    rep.update(model.to_dict())
    rep["force_points"] = points
    rep["bench"] = bp.to_dict()
    rep["sensors"] = SensorParams.from_profile(profile.bench.sensors).__dict__
    return rep
