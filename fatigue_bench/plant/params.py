"""Plant parameters: a frozen dataclass in SI, packed into a flat array for the compiled core.

The compiled functions take ``p : ndarray, shape (N_PARAMS,)`` and read it with
the index constants below, so that numba sees only flat float arrays.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..profile.schema import Bench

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


# index constants into BenchParams.to_array(), generated from the field order
_NAMES = [f.name for f in fields(BenchParams)]
(
    P_L,
    P_M,
    P_SP,
    P_SN,
    P_V0P,
    P_V0N,
    P_PS,
    P_PATM,
    P_K,
    P_R,
    P_T,
    P_CMAX,
    P_B,
    P_CLIN,
    P_CLOUT,
    P_XLAM,
    P_UMAX,
    P_VDYN,
    P_VW,
    P_VZ,
    P_FV,
    P_FC,
    P_FS,
    P_VS,
    P_VSTICK,
    P_KSTOP,
    P_CSTOP,
    P_YS,
    P_KS,
    P_CS,
    P_SSTOP,
    # derived constants appended by to_array()
    P_KFLOW,  # rho0 sqrt(T0 / T)
    P_PHIL,  # normalised flow at the laminar ratio
    P_LSLOPE,  # phi_l / (1 - laminar_ratio)
    P_KRT,  # k r T
    P_INV1B,  # 1 / (1 - b)
    P_INVM,  # 1 / M
) = range(len(_NAMES) + 6)
N_PARAMS = P_INVM + 1
_DERIVED = ("k_flow", "phi_laminar", "laminar_slope", "krt", "inv_1_minus_b", "inv_mass")
#: the flat model's names in order, with its size (a job carries it: link/job.py)
MODEL_SIGNATURE = f"bench_params/{N_PARAMS}:" + ",".join(_NAMES + list(_DERIVED))
assert _NAMES[P_SSTOP] == "stop_area_m2" and _NAMES[P_CMAX] == "c_max_m3_s_pa"
assert P_KFLOW == len(_NAMES)

#: state layout of the plant: pressures (Pa), velocity (m/s), position (m), spool (V, V/s)
X_PP, X_PN, X_V, X_Y, X_XV, X_XVD = range(6)
N_STATE = 6
