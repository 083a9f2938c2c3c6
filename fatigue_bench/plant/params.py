"""Plant parameters: a frozen dataclass in SI, packed into a flat array for the compiled core.

The compiled functions take ``p : ndarray, shape (N_PARAMS,)`` and read it with
the index constants below, so that numba sees only flat float arrays.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..profile.schema import Bench
from ..spec.layout import Field, Layout

RHO0 = 1.185  # kg/m3, ISO 6358 reference density
T0 = 293.15  # K, ISO 6358 reference temperature


@dataclass(frozen=True)
class BenchParams:
    """Every plant parameter in SI (``docs/bench.md`` section 1)."""

    stroke_m: float
    mass_kg: float
    area_p_m2: float
    area_n_m2: float
    dead_volume_p_m3: float
    dead_volume_n_m3: float
    supply_pressure_pa: float
    atmospheric_pressure_pa: float
    polytropic_index: float
    gas_constant_j_kg_k: float
    temperature_k: float
    c_max_m3_s_pa: float
    critical_ratio: float
    c_leak_in_m3_s_pa: float
    c_leak_out_m3_s_pa: float
    laminar_ratio: float
    u_max_v: float
    valve_dynamics: float  # 1.0 on, 0.0 off
    valve_omega_rad_s: float
    valve_damping: float
    viscous_n_s_m: float
    coulomb_n: float
    static_n: float
    stribeck_velocity_m_s: float
    stick_velocity_m_s: float
    stop_stiffness_n_m: float
    stop_damping_n_s_m: float
    structure_position_m: float
    structure_stiffness_n_m: float
    structure_damping_n_s_m: float
    stop_area_m2: float

    @classmethod
    def from_bench(cls, b: Bench) -> BenchParams:
        bore, rod = b.bore_m, b.rod_m
        return cls(
            stroke_m=b.stroke_m,
            mass_kg=b.mass_kg,
            area_p_m2=math.pi * bore**2 / 4,
            area_n_m2=math.pi * (bore**2 - rod**2) / 4,
            dead_volume_p_m3=b.dead_volume_p_m3,
            dead_volume_n_m3=b.dead_volume_n_m3,
            supply_pressure_pa=b.supply_pressure_pa,
            atmospheric_pressure_pa=b.atmospheric_pressure_pa,
            polytropic_index=b.polytropic_index,
            gas_constant_j_kg_k=b.gas_constant_j_kg_k,
            temperature_k=b.temperature_k,
            c_max_m3_s_pa=b.valve.c_max_m3_s_pa,
            critical_ratio=b.valve.critical_ratio,
            c_leak_in_m3_s_pa=b.valve.c_leak_in_m3_s_pa,
            c_leak_out_m3_s_pa=b.valve.c_leak_out_m3_s_pa,
            laminar_ratio=b.valve.laminar_ratio,
            u_max_v=b.valve.u_max_v,
            valve_dynamics=1.0 if b.valve.dynamics else 0.0,
            valve_omega_rad_s=2 * math.pi * b.valve.natural_frequency_hz,
            valve_damping=b.valve.damping_ratio,
            viscous_n_s_m=b.friction.viscous_n_s_m,
            coulomb_n=b.friction.coulomb_n,
            static_n=b.friction.static_n,
            stribeck_velocity_m_s=b.friction.stribeck_velocity_m_s,
            stick_velocity_m_s=b.friction.stick_velocity_m_s,
            stop_stiffness_n_m=b.end_stops.stiffness_n_m,
            stop_damping_n_s_m=b.end_stops.damping_n_s_m,
            structure_position_m=b.structure.position_m,
            structure_stiffness_n_m=b.structure.stiffness_n_m,
            structure_damping_n_s_m=b.structure.damping_n_s_m,
            stop_area_m2=b.structure.stop_area_m2,
        )

    @property
    def krt(self) -> float:
        return self.polytropic_index * self.gas_constant_j_kg_k * self.temperature_k

    @property
    def eq7_offset_n(self) -> float:
        """``(S_P - S_N - S_stop) p_atm``: the offset of the paper's Eq. 7 (N)."""
        return (self.area_p_m2 - self.area_n_m2 - self.stop_area_m2) * self.atmospheric_pressure_pa

    def with_(self, **changes) -> BenchParams:
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    def to_array(self) -> np.ndarray:
        """Flat parameters followed by derived constants the compiled core reuses."""
        base = [getattr(self, f.name) for f in fields(self)]
        b, xl = self.critical_ratio, self.laminar_ratio
        s_l = (xl - b) / (1 - b)
        phi_l = math.sqrt(max(1 - s_l * s_l, 0.0))
        derived = [
            RHO0 * math.sqrt(T0 / self.temperature_k),
            phi_l,
            phi_l / (1 - xl),
            self.krt,
            1.0 / (1 - b),
            1.0 / self.mass_kg,
        ]
        return np.array(base + derived, dtype=np.float64)


_DERIVED = (
    ("k_flow", "rho0 sqrt(T0 / T), ISO 6358's density correction"),
    ("phi_laminar", "the normalised flow at the laminar ratio"),
    ("laminar_slope", "phi_laminar / (1 - laminar_ratio)"),
    ("krt", "k r T (J/kg)"),
    ("inv_1_minus_b", "1 / (1 - b)"),
    ("inv_mass", "1 / M (1/kg)"),
)

#: the flat model the compiled code reads: every BenchParams field in order, then the
#: derived constants :meth:`BenchParams.to_array` appends
PARAMS = Layout(
    "bench_params",
    1,
    [Field(f.name, f"BenchParams.{f.name}") for f in fields(BenchParams)]
    + [Field(name, doc) for name, doc in _DERIVED],
)
_P = PARAMS.index
P_L = _P.stroke_m
P_M = _P.mass_kg
P_SP = _P.area_p_m2
P_SN = _P.area_n_m2
P_V0P = _P.dead_volume_p_m3
P_V0N = _P.dead_volume_n_m3
P_PS = _P.supply_pressure_pa
P_PATM = _P.atmospheric_pressure_pa
P_K = _P.polytropic_index
P_R = _P.gas_constant_j_kg_k
P_T = _P.temperature_k
P_CMAX = _P.c_max_m3_s_pa
P_B = _P.critical_ratio
P_CLIN = _P.c_leak_in_m3_s_pa
P_CLOUT = _P.c_leak_out_m3_s_pa
P_XLAM = _P.laminar_ratio
P_UMAX = _P.u_max_v
P_VDYN = _P.valve_dynamics
P_VW = _P.valve_omega_rad_s
P_VZ = _P.valve_damping
P_FV = _P.viscous_n_s_m
P_FC = _P.coulomb_n
P_FS = _P.static_n
P_VS = _P.stribeck_velocity_m_s
P_VSTICK = _P.stick_velocity_m_s
P_KSTOP = _P.stop_stiffness_n_m
P_CSTOP = _P.stop_damping_n_s_m
P_YS = _P.structure_position_m
P_KS = _P.structure_stiffness_n_m
P_CS = _P.structure_damping_n_s_m
P_SSTOP = _P.stop_area_m2
P_KFLOW = _P.k_flow
P_PHIL = _P.phi_laminar
P_LSLOPE = _P.laminar_slope
P_KRT = _P.krt
P_INV1B = _P.inv_1_minus_b
P_INVM = _P.inv_mass
N_PARAMS = PARAMS.size
#: the flat model's names in order, with its size (a job carries it: link/job.py)
MODEL_SIGNATURE = f"bench_params/{N_PARAMS}:" + ",".join(PARAMS.names())

#: the plant's state: pressures (Pa), velocity (m/s), position (m), spool (V, V/s)
PLANT_STATE = Layout(
    "plant_state",
    1,
    [
        Field("p_p", "chamber P's pressure (Pa)"),
        Field("p_n", "chamber N's pressure (Pa)"),
        Field("v", "the carriage's velocity (m/s)"),
        Field("y", "the carriage's position (m)"),
        Field("x_v", "the spool's position, in volts of command"),
        Field("x_v_dot", "the spool's velocity (V/s)"),
    ],
)
_X = PLANT_STATE.index
X_PP, X_PN, X_V, X_Y, X_XV, X_XVD = _X.p_p, _X.p_n, _X.v, _X.y, _X.x_v, _X.x_v_dot
N_STATE = PLANT_STATE.size
