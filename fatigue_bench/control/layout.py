"""The controller's flat arrays, declared once: the reference row, the constants, the state.

The compiled step reads them by name (``ref[R.y_d]``, ``c[C.k_y]``, ``st[S.mode]``).
The state is a float vector because it is what a run stores to resume bit for bit;
its discrete entries (the mode, flags, sample counters) hold small whole numbers,
compared with the named constants below.
"""

from __future__ import annotations

from ..profile.force_schema import MAX_APPROACH_POINTS as POINTS
from ..profile.force_schema import MAX_BLOCKS as BLOCKS
from ..spec.layout import Field, Layout

REF = Layout(
    "reference_row",
    1,
    [
        Field("y_d", "desired position (m)"),
        Field("v_d", "desired velocity (m/s)"),
        Field("a_d", "desired acceleration (m/s^2)"),
        Field("j_d", "desired jerk (m/s^3)"),
        Field("f_d", "desired force, Eq. 7 (N, the baseline included)"),
        Field("p_pd", "reference pressure of chamber P along the force reference (Pa)"),
        Field("p_nd", "reference pressure of chamber N (Pa)"),
        Field("u_d", "reference command along the force reference (V)"),
        Field("k_p", "scheduled gain K_P of Eq. 16 (V/Pa)"),
        Field("k_n", "scheduled gain K_N of Eq. 16 (V/Pa)"),
        Field("want_force", "1 where the paper's supervisor wants force control, else 0"),
        Field("u_ff", "feed-forward learnt from cycle to cycle (V; 0 without learning)"),
        Field("fdot_d", "rate of the desired force (N/s)"),
        Field("fdot_lead", "rate of the desired force a little ahead (N/s): friction turns early"),
    ],
)

CONST = Layout(
    "controller_constants",
    1,
    [
        Field("dt", "control period T (s)"),
        Field("w2", "omega_ol^2 of the position model (1/s^2)"),
        Field("two_zw", "2 zeta_ol omega_ol (1/s)"),
        Field("b", "input gain b of the position model (m/s^3/V)"),
        Field("k_y", "position error gain K_y2 (1/s^3)"),
        Field("k_v", "velocity error gain K_v2 (1/s^2)"),
        Field("k_a", "acceleration error gain K_a2 (1/s)"),
        Field("mass", "moving mass M (kg)"),
        Field("f_v", "viscous friction f_v (N s/m)"),
        Field("s_p", "piston area S_P (m^2)"),
        Field("s_n", "annulus area S_N (m^2)"),
        Field("f_pn0", "(S_P - S_N) p_atm: the pneumatic force's atmospheric offset (N)"),
        Field("f_eq7", "(S_P - S_N - S_stop) p_atm: the offset of Eq. 7 (N)"),
        Field("u_max", "command saturation (V)"),
        Field("strategy", "switching strategy code (control/strategies.py)"),
        Field("k_pf", "correction gain of the model-based pressure filter (0..1)"),
        Field("obs_a", "observer A_d, 4x4 row-major", 16),
        Field("obs_b", "observer B_d (input: pneumatic force)", 4),
        Field("obs_l", "observer gain L", 4),
        Field("tr_a", "transfer transient: discrete A, 3x3 row-major", 9),
        Field("tr_k", "transfer transient gains [k_y, k_v, k_a]", 3),
        Field("tr_b", "transfer transient: discrete input (a jerk held over a period)", 3),
        Field("u_gov", "position law: the command the governed reference keeps within (V; 0: off)"),
        Field("decay", "per-period decay of the bumpless offset, exp(-T / tau_b)"),
        Field("v_app", "contact strategy: approach speed (m/s)"),
        Field("f_detect", "contact strategy: force that counts as contact (N)"),
        Field("n_app", "contact strategy: longest approach (samples) before switching anyway"),
        Field("load_cell", "1 if a load cell is fitted, else 0"),
        Field("fs_nominal", "nominal static friction (N), for contact detection on the observer"),
        Field("app_lead", "soft landing: how far the creep may run ahead of the carriage (m)"),
        Field("law", "force law code: LAW_PRESSURES (Eq. 16) or LAW_LOAD_CELL"),
        Field("l_ki", "load loop: integral gain (1/s)"),
        Field("l_kp", "load loop: proportional gain (-)"),
        Field("l_imax", "load loop: largest integral correction (N)"),
        Field("l_fc", "load loop: Coulomb friction F_c compensated (nominal, N)"),
        Field("l_fs", "load loop: static friction F_s compensated (nominal, N)"),
        Field("l_vs", "load loop: Stribeck velocity v_s (nominal, m/s)"),
        Field("l_ks", "load loop: the structure's stiffness (nominal, N/m): v_d = dF_d/dt / k_s"),
        Field("l_damp", "load loop: damping injected on the velocity error (N s/m)"),
        Field("l_fdot0", "load loop: force rate over which the friction compensation turns (N/s)"),
        Field("l_decay", "load loop: per-sample decay of the handover at a turn of the reference"),
        Field("l_lead", "load loop: samples the friction compensation looks ahead"),
        Field("ft_f0", "force table: first force (N)"),
        Field("ft_df", "force table: step (N)"),
        Field("ft_u", "force table: command holding each force at rest (V)", 21),
        Field("ft_kf", "force table: gain K_F of the force-error pole (V/N)", 21),
        Field("ft_inv_bf", "force table: 1/b_F, the command per force rate (V s/N)", 21),
        Field("pf_base", "load phase: the baseline force of Eq. 7 (N)"),
        Field("pf_plateau", "load phase: the plateau above the baseline (N; a block "
              "programme's first peak)"),
        Field("pf_up", "load phase: samples of the ramp up"),
        Field("pf_hold", "load phase: samples of the hold"),
        Field("pf_down", "load phase: samples of the ramp down"),
        Field("pf_wave", "load phase: the load cycles' shape after the hold (WAVE_*; 0: none)"),
        Field("pf_period", "load phase: samples of a load cycle"),
        Field("pf_cycles", "load phase: load cycles after the hold (every block, repeated)"),
        Field("pf_edge", "load phase: a square's edges, in shares of a load cycle"),
        Field("pf_blocks", "load phase: blocks of the programme (1: constant amplitude)"),
        Field("pf_round", "load phase: load cycles of one run through the blocks"),
        Field("pb_cycles", "each block: its load cycles", BLOCKS),
        Field("pb_peak", "each block: its peak above the baseline (N)", BLOCKS),
        Field("pb_valley", "each block: its valley above the baseline (N)", BLOCKS),
        Field("pb_limit", "each block: the largest correction of its peak or valley (N; a "
              "history's: the largest share of a swing, in pb_limit[0])", BLOCKS),
        Field("pf_points", "load phase: a history's turning points this approach (0: none)"),
        Field("pv_level", "a history's turning points this approach, from a valley (N above "
              "the baseline)", POINTS),
        Field("pf_gain", "peak-valley compensation: share of a miss corrected (0: off)"),
        Field("pf_alpha", "peak-valley compensation: the load's low-pass, per sample"),
        Field("in_pos", "in-position window: at rest, a position error within it is none (m)"),
        Field("k_pf_app", "the pressure filter's correction gain while a creep approaches the "
              "structure (0..1)"),
        Field("k_hold", "in position: the jerk per newton of net pneumatic force, which the "
              "law takes to zero (1/(kg s))"),
        Field("k_still", "soft landing: the velocity estimate's low-pass gain per sample (at "
              "rest under half the creep's speed)"),
    ],
)

STATE = Layout(
    "controller_state",
    1,
    [
        Field("y_hat", "observer: position (m)"),
        Field("v_hat", "observer: velocity (m/s)"),
        Field("d_hat", "observer: unknown force (dry friction, contact, model error) (N)"),
        Field("u_prev", "the command of the previous period (V)"),
        Field("mode", "the acting law: MODE_POSITION or MODE_FORCE"),
        Field("u_offset", "bumpless-transfer offset (V)"),
        Field("f_prev", "pneumatic force estimate of the previous period (N)"),
        Field("started", "1 once the first sample has been seen"),
        Field("u_law", "the acting law's command, before offset and feed-forward (V)"),
        Field("p_p_hat", "filtered pressure of chamber P (Pa)"),
        Field("p_n_hat", "filtered pressure of chamber N (Pa)"),
        Field("dd_hat", "observer: rate of the unknown force (N/s)"),
        Field("e_y", "transfer transient: position (m)"),
        Field("e_v", "transfer transient: velocity (m/s)"),
        Field("e_a", "transfer transient: acceleration (m/s^2)"),
        Field("approach_k", "contact strategy: samples since the approach began (-1: none)"),
        Field("contact_seen", "contact strategy: 1 once contact is sensed in this force phase"),
        Field("approach_dy", "soft landing: the creep's offset of the position reference (m)"),
        Field("u_feedback", "the feedback part of the acting law's command (V)"),
        Field("load_k", "samples since the load phase began at a sensed contact (-1: none)"),
        Field("f_start", "the load sensed when the load phase began (N)"),
        Field("load_int", "load loop: integral of the load error, times its gain (N)"),
        Field("f_ref", "the force reference tracked at this sample (N)"),
        Field("fdot_prev", "load loop: the reference's rate at the previous sample (N/s)"),
        Field("f_friction", "load loop: the friction compensation of the previous sample (N)"),
        Field("f_handover", "load loop: what the last stretch's correction hands over (N)"),
        Field("w_half", "compensation: the window the load is in (2i: peak i, 2i+1: valley i)"),
        Field("w_extreme", "compensation: the window's extreme load so far (N)"),
        Field("w_load", "compensation: the load low-passed (N)"),
        Field("w_dpeak", "compensation: the correction of each block's commanded peak (N)",
              BLOCKS),
        Field("w_dvalley", "compensation: the correction of each block's commanded valley "
              "(N)", BLOCKS),
        Field("w_gain_peak", "compensation of a history: the share of each swing up to a "
              "peak added to its command"),
        Field("w_gain_valley", "compensation of a history: the share of each swing down to a "
              "valley added to its command"),
        Field("v_still", "soft landing: the velocity estimate low-passed (m/s)"),
    ],
)

R, C, S = REF.index, CONST.index, STATE.index

MODE_POSITION, MODE_FORCE = 0.0, 1.0
LAW_PRESSURES, LAW_LOAD_CELL = 0.0, 1.0
#: points of the force tables (the inner force loop's gains along the force)
FORCE_TABLE = 21
