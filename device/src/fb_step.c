/* fb_step.c: the controller step (fatigue_bench/control/step.py, strategies.py,
 * load_law.py) and the chamber model it predicts with (fatigue_bench/plant/flow.py,
 * model.py), in C. Each function names the Python one it equals; the operations are in
 * the same order, min and max keep Python's rule (the first argument unless the second
 * is strictly beyond it), so that the results are the same to the last bit. */
#include "fb_step.h"

#include <math.h>

/* pi, as Python's math.pi (M_PI is POSIX, not C99) */
#define FB_PI 3.14159265358979323846

static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* ---- plant/flow.py ----------------------------------------------------------------- */
static void phi(double x, double b, double xl, double inv1b, double lslope, double *f,
                double *df) {
    if (x <= b) {
        *f = 1.0;
        *df = 0.0;
    } else if (x <= xl) {
        double s = (x - b) * inv1b;
        double r = sqrt(py_max(1.0 - s * s, 1e-300));
        *f = r;
        *df = -s * inv1b / r;
    } else if (x >= 1.0) {
        *f = 0.0;
        *df = -lslope;
    } else {
        *f = lslope * (1.0 - x);
        *df = -lslope;
    }
}

/* mass_flow: (m, dm/dp1, dm/dp2) from port 1 to port 2 through conductance cc */
static void mass_flow(double cc, double p1, double p2, const double *p, double *m,
                      double *d1, double *d2) {
    double k, b, xl, inv1b, lslope, x, f, df;
    if (cc <= 0.0) {
        *m = *d1 = *d2 = 0.0;
        return;
    }
    k = cc * p[P_k_flow];
    b = p[P_critical_ratio];
    xl = p[P_laminar_ratio];
    inv1b = p[P_inv_1_minus_b];
    lslope = p[P_laminar_slope];
    if (p1 >= p2) {
        x = p2 / p1;
        phi(x, b, xl, inv1b, lslope, &f, &df);
        *m = k * p1 * f;
        *d1 = k * (f - x * df);
        *d2 = k * df;
        return;
    }
    x = p1 / p2;
    phi(x, b, xl, inv1b, lslope, &f, &df);
    *m = -k * p2 * f;
    *d1 = -k * df;
    *d2 = -k * (f - x * df);
}

/* chamber_flow: (q, dq/dpc) into a chamber at pc from its valve at opening u */
static void chamber_flow(double u, double pc, const double *p, double *q, double *dq) {
    double umax = p[P_u_max_v];
    double uc = py_min(py_max(u, -umax), umax);
    double c_in = p[P_c_leak_in_m3_s_pa] + p[P_c_max_m3_s_pa] * py_max(uc, 0.0) / umax;
    double c_out = p[P_c_leak_out_m3_s_pa] + p[P_c_max_m3_s_pa] * py_max(-uc, 0.0) / umax;
    double m_in, d_in1, dmin_dpc, m_out, dmout_dpc, d_out2;
    mass_flow(c_in, p[P_supply_pressure_pa], pc, p, &m_in, &d_in1, &dmin_dpc);
    mass_flow(c_out, pc, p[P_atmospheric_pressure_pa], p, &m_out, &dmout_dpc, &d_out2);
    *q = m_in - m_out;
    *dq = dmin_dpc - dmout_dpc;
}

/* ---- plant/model.py ---------------------------------------------------------------- */
static void chamber_rates(double u, double pp, double pn, double y, double v, const double *p,
                          double *fp, double *fn, double *jp, double *jn) {
    double half = 0.5 * p[P_stroke_m];
    double vp = py_max(p[P_dead_volume_p_m3] + p[P_area_p_m2] * (half + y),
                       0.5 * p[P_dead_volume_p_m3]);
    double vn = py_max(p[P_dead_volume_n_m3] + p[P_area_n_m2] * (half - y),
                       0.5 * p[P_dead_volume_n_m3]);
    double krt = p[P_krt], k = p[P_polytropic_index];
    double qp, dqp, qn, dqn;
    chamber_flow(u, pp, p, &qp, &dqp);
    chamber_flow(-u, pn, p, &qn, &dqn);
    *fp = (krt * qp - k * p[P_area_p_m2] * pp * v) / vp;
    *fn = (krt * qn + k * p[P_area_n_m2] * pn * v) / vn;
    *jp = (krt * dqp - k * p[P_area_p_m2] * v) / vp;
    *jn = (krt * dqn + k * p[P_area_n_m2] * v) / vn;
}

static double eq7_force(double pp, double pn, double s_p, double s_n, double offset) {
    return s_p * pp - s_n * pn - offset;
}

/* ---- control/step.py --------------------------------------------------------------- */
static double row4(const double *c, int at, double z0, double z1, double z2, double z3) {
    return c[at] * z0 + c[at + 1] * z1 + c[at + 2] * z2 + c[at + 3] * z3;
}

static double row3(const double *c, int at, double z0, double z1, double z2) {
    return c[at] * z0 + c[at + 1] * z1 + c[at + 2] * z2;
}

static void filter_pressures(double *st, const double *meas, const double *c,
                             const double *p_nom) {
    double dt, fp, fn, jp, jn, pp, pnn, g;
    if (st[S_started] == 0.0) {
        st[S_p_p_hat] = meas[M_p_p];
        st[S_p_n_hat] = meas[M_p_n];
        return;
    }
    dt = c[C_dt];
    chamber_rates(st[S_u_prev], st[S_p_p_hat], st[S_p_n_hat], st[S_y_hat], st[S_v_hat], p_nom,
                  &fp, &fn, &jp, &jn);
    pp = st[S_p_p_hat] + dt * fp / (1.0 - dt * jp);
    pnn = st[S_p_n_hat] + dt * fn / (1.0 - dt * jn);
    /* creeping on to the structure, the model carries the estimate */
    g = (st[S_approach_k] >= 0.0 && st[S_contact_seen] < 0.5) ? c[C_k_pf_app] : c[C_k_pf];
    st[S_p_p_hat] = pp + g * (meas[M_p_p] - pp);
    st[S_p_n_hat] = pnn + g * (meas[M_p_n] - pnn);
}

static double observe(double *st, const double *meas, const double *c, const double *p_nom) {
    double fpn;
    filter_pressures(st, meas, c, p_nom);
    fpn = eq7_force(st[S_p_p_hat], st[S_p_n_hat], c[C_s_p], c[C_s_n], c[C_f_pn0]);
    if (st[S_started] == 0.0) {
        st[S_y_hat] = meas[M_y];
        st[S_v_hat] = 0.0;
        st[S_d_hat] = fpn;
        st[S_dd_hat] = 0.0;
        st[S_started] = 1.0;
    } else {
        double z0 = st[S_y_hat], z1 = st[S_v_hat], z2 = st[S_d_hat], z3 = st[S_dd_hat];
        double f0 = st[S_f_prev];
        int a = C_obs_a, b = C_obs_b;
        double b0 = row4(c, a, z0, z1, z2, z3) + c[b] * f0;
        double b1 = row4(c, a + 4, z0, z1, z2, z3) + c[b + 1] * f0;
        double b2 = row4(c, a + 8, z0, z1, z2, z3) + c[b + 2] * f0;
        double b3 = row4(c, a + 12, z0, z1, z2, z3) + c[b + 3] * f0;
        double e = meas[M_y] - b0;
        st[S_y_hat] = b0 + c[C_obs_l] * e;
        st[S_v_hat] = b1 + c[C_obs_l + 1] * e;
        st[S_d_hat] = b2 + c[C_obs_l + 2] * e;
        st[S_dd_hat] = b3 + c[C_obs_l + 3] * e;
    }
    st[S_f_prev] = fpn;
    return (fpn - c[C_f_v] * st[S_v_hat] - st[S_d_hat]) / c[C_mass];
}

static double position_law(double *st, double a_hat, const double *ref, const double *c,
                           double dy, double dv, double *u_fb) {
    double e_y = st[S_e_y], e_v = st[S_e_v], e_a = st[S_e_a];
    double j_tr = -row3(c, C_tr_k, e_y, e_v, e_a);
    double err = st[S_y_hat] - ref[R_y_d] - dy - e_y;
    double j_c, j_hold = 0.0;
    if (ref[R_v_d] == 0.0 && ref[R_a_d] == 0.0 && dy == 0.0 && dv == 0.0 &&
        fabs(err) < c[C_in_pos]) {
        /* in position: no push towards a breakaway that would slip past, and the net
           push taken to zero (static friction holds the carriage with all its margin) */
        err = 0.0;
        j_hold = c[C_k_hold] * st[S_f_prev];
    }
    j_c = ref[R_j_d] + j_tr - c[C_k_a] * (a_hat - ref[R_a_d] - e_a) -
          c[C_k_v] * (st[S_v_hat] - ref[R_v_d] - dv - e_v) - c[C_k_y] * err - j_hold;
    *u_fb = (j_c - ref[R_j_d] - j_tr) / c[C_b];
    return (c[C_w2] * st[S_v_hat] + c[C_two_zw] * a_hat + j_c) / c[C_b];
}

static void advance_transient(double *st, const double *c) {
    double e0 = st[S_e_y], e1 = st[S_e_v], e2 = st[S_e_a];
    int a = C_tr_a;
    st[S_e_y] = row3(c, a, e0, e1, e2);
    st[S_e_v] = row3(c, a + 3, e0, e1, e2);
    st[S_e_a] = row3(c, a + 6, e0, e1, e2);
}

/* Keep the position law's command within the valve: where it would pass u_gov, the
   reference the law tracks (y_d + e_r) takes the jerk the valve cannot give. */
static double govern(double *st, const double *c, double u_law, double u_rest) {
    double u = u_law + u_rest, lim = c[C_u_gov], du, dj;
    if (fabs(u) <= lim) return u_law;
    du = (u > 0.0 ? lim : -lim) - u;
    dj = c[C_b] * du;
    st[S_e_y] += c[C_tr_b] * dj;
    st[S_e_v] += c[C_tr_b + 1] * dj;
    st[S_e_a] += c[C_tr_b + 2] * dj;
    return u_law + du;
}

static double force_law(const double *st, const double *ref, double *u_fb) {
    double fb = -ref[R_k_p] * (st[S_p_p_hat] - ref[R_p_pd]) -
                ref[R_k_n] * (st[S_p_n_hat] - ref[R_p_nd]);
    *u_fb = fb;
    return ref[R_u_d] + fb;
}

/* ---- control/strategies.py --------------------------------------------------------- */
static double desired_position(const double *ref, double *dy, double *dv) {
    *dy = *dv = 0.0;
    return ref[R_want_force] > 0.5 ? FB_MODE_FORCE : FB_MODE_POSITION;
}

static double contact(double *st, const double *meas, const double *ref, const double *c,
                      double *dy, double *dv) {
    int seen;
    *dy = *dv = 0.0;
    if (!(ref[R_want_force] > 0.5)) {
        st[S_approach_k] = -1.0;
        st[S_contact_seen] = 0.0;
        return FB_MODE_POSITION;
    }
    if (st[S_contact_seen] > 0.5) return FB_MODE_FORCE;
    st[S_approach_k] = st[S_approach_k] < 0.0 ? 0.0 : st[S_approach_k] + 1.0;
    if (c[C_load_cell] > 0.5)
        seen = meas[M_load] > c[C_f_detect];
    else
        seen = st[S_d_hat] > c[C_fs_nominal] + c[C_f_detect];
    if (seen || st[S_approach_k] >= c[C_n_app]) {
        st[S_contact_seen] = 1.0;
        return FB_MODE_FORCE;
    }
    *dy = c[C_v_app] * st[S_approach_k] * c[C_dt];
    *dv = c[C_v_app];
    return FB_MODE_POSITION;
}

static double soft_landing(double *st, const double *meas, const double *ref, const double *c,
                           double *dy, double *dv) {
    double old, d, behind;
    *dy = *dv = 0.0;
    if (!(ref[R_want_force] > 0.5)) {
        st[S_approach_k] = st[S_load_k] = -1.0;
        st[S_contact_seen] = st[S_approach_dy] = st[S_v_still] = 0.0;
        return FB_MODE_POSITION;
    }
    if (st[S_contact_seen] > 0.5) {
        st[S_load_k] += 1.0;
        return FB_MODE_FORCE;
    }
    st[S_approach_k] = st[S_approach_k] < 0.0 ? 0.0 : st[S_approach_k] + 1.0;
    if (meas[M_load] > c[C_f_detect] || st[S_approach_k] >= c[C_n_app]) {
        double f = meas[M_load];
        st[S_contact_seen] = 1.0;
        st[S_load_k] = 0.0;
        st[S_f_start] = f == f ? f : c[C_pf_base];
        return FB_MODE_FORCE;
    }
    old = st[S_approach_dy];
    d = py_min(old + c[C_v_app] * c[C_dt], st[S_y_hat] + c[C_app_lead] - ref[R_y_d]);
    st[S_v_still] += c[C_k_still] * (st[S_v_hat] - st[S_v_still]);
    behind = st[S_y_hat] - c[C_app_lead] - ref[R_y_d];
    /* a carriage at rest beyond the move's end, pushed by less than the sliding friction,
       is not pulled back */
    if (d < behind && ref[R_v_d] == 0.0 && ref[R_a_d] == 0.0 &&
        fabs(st[S_v_still]) < 0.5 * c[C_v_app] && st[S_f_prev] < c[C_l_fc]) {
        st[S_approach_dy] = *dy = behind;
        *dv = c[C_v_app]; /* the reference moves on at the creep's speed */
        return FB_MODE_POSITION;
    }
    d = py_max(d, 0.0);
    st[S_approach_dy] = d;
    *dy = d;
    *dv = (d - old) / c[C_dt];
    return FB_MODE_POSITION;
}

static double supervise(double *st, const double *meas, const double *ref, const double *c,
                        double *dy, double *dv) {
    double code = c[C_strategy];
    if (code == FB_STRATEGY_CONTACT) return contact(st, meas, ref, c, dy, dv);
    if (code == FB_STRATEGY_SOFT_LANDING) return soft_landing(st, meas, ref, c, dy, dv);
    return desired_position(ref, dy, dv);
}

/* ---- control/load_law.py ----------------------------------------------------------- */
static double table(const double *c, int at, double f) {
    double x = (f - c[C_ft_f0]) / c[C_ft_df], w;
    int i;
    if (x <= 0.0) return c[at];
    if (x >= FB_FORCE_TABLE - 1) return c[at + FB_FORCE_TABLE - 1];
    i = (int)x;
    w = x - i;
    return c[at + i] * (1.0 - w) + c[at + i + 1] * w;
}

/* references/waveform.py:wave_shape */
static void wave_shape(double kind, double phase, double edge, double *s, double *ds) {
    double a, lo, hi;
    if (kind == 1.0) { /* sine */
        a = 2.0 * FB_PI * phase;
        *s = 0.5 * (1.0 + cos(a));
        *ds = -FB_PI * sin(a);
        return;
    }
    if (kind == 2.0) { /* triangle */
        if (phase < 0.5) {
            *s = 1.0 - 2.0 * phase;
            *ds = -2.0;
        } else {
            *s = 2.0 * phase - 1.0;
            *ds = 2.0;
        }
        return;
    }
    lo = 0.25 - 0.5 * edge; /* square: straight edges */
    hi = 0.75 - 0.5 * edge;
    if (phase < lo) {
        *s = 1.0;
        *ds = 0.0;
    } else if (phase < lo + edge) {
        *s = 1.0 - (phase - lo) / edge;
        *ds = -1.0 / edge;
    } else if (phase < hi) {
        *s = 0.0;
        *ds = 0.0;
    } else if (phase < hi + edge) {
        *s = (phase - hi) / edge;
        *ds = 1.0 / edge;
    } else {
        *s = 1.0;
        *ds = 0.0;
    }
}

/* control/load_law.py:block_of */
static int block_of(const double *c, double i) {
    double r = fmod(i, c[C_pf_round]);
    int n = (int)c[C_pf_blocks], b;
    for (b = 0; b < n - 1; b++) {
        r -= c[C_pb_cycles + b];
        if (r < 0.0) return b;
    }
    return n - 1;
}

static double commanded_peak(const double *st, const double *c, int b) {
    return c[C_pf_base] + c[C_pb_peak + b] + st[S_w_dpeak + b];
}

/* control/load_law.py:history_point */
static double history_point(const double *c, int k) {
    return k >= 0 ? c[C_pv_level + k] : c[C_pf_plateau];
}

static double history_peak(const double *st, const double *c, int k, double top) {
    double a;
    if (k < 0) return top;
    a = c[C_pv_level + k];
    return c[C_pf_base] + a + st[S_w_gain_peak] * (a - history_point(c, k - 1));
}

/* control/load_law.py:cycle_levels */
static void cycle_levels(const double *st, const double *c, double i, double top,
                         double *before, double *valley, double *after) {
    double base = c[C_pf_base], v;
    int k, b;
    if (c[C_pf_points] > 0.0) {
        k = (int)(2.0 * i);
        v = c[C_pv_level + k];
        *valley = base + v + st[S_w_gain_valley] * (v - history_point(c, k - 1));
        *before = history_peak(st, c, k - 1, top);
        *after = history_peak(st, c, k + 1, top);
        return;
    }
    b = block_of(c, i);
    *before = i >= 1.0 ? commanded_peak(st, c, block_of(c, i - 1.0)) : top;
    *valley = base + c[C_pb_valley + b] + st[S_w_dvalley + b];
    *after = commanded_peak(st, c, b);
}

static void load_phase_reference(const double *st, const double *c, double j, double *f_d,
                                 double *fdot) {
    double dt = c[C_dt];
    double base = c[C_pf_base];
    double up = c[C_pf_up], hold = c[C_pf_hold], down = c[C_pf_down];
    double top = c[C_pf_wave] > 0.0 ? commanded_peak(st, c, 0) : base + c[C_pf_plateau];
    double f0 = st[S_f_start];
    double period, n, x, i, s, ds, before, valley, after, hi;
    if (j <= up) {
        *f_d = f0 + (top - f0) * j / up;
        *fdot = (top - f0) / (up * dt);
        return;
    }
    if (j <= up + hold) {
        *f_d = top;
        *fdot = 0.0;
        return;
    }
    j -= up + hold;
    if (c[C_pf_wave] > 0.0) {
        period = c[C_pf_period];
        n = c[C_pf_cycles];
        if (j <= n * period) {
            x = j / period;
            i = floor(x);
            wave_shape(c[C_pf_wave], x - i, c[C_pf_edge], &s, &ds);
            cycle_levels(st, c, py_min(i, n - 1.0), top, &before, &valley, &after);
            /* down from the peak before (at i = n: the last peak itself), up to the next */
            hi = (x - i < 0.5 && i < n) ? before : after;
            *f_d = valley + (hi - valley) * s;
            *fdot = (hi - valley) * ds / (period * dt);
            return;
        }
        j -= n * period;
        cycle_levels(st, c, n - 1.0, top, &before, &valley, &after);
        top = after;
    }
    if (j <= down) {
        *f_d = top - (top - base) * j / down;
        *fdot = -(top - base) / (down * dt);
    } else {
        *f_d = base;
        *fdot = 0.0;
    }
}

/* control/load_law.py:adapt_history */
static void adapt_history(double *st, const double *c, int k, double e) {
    double target = c[C_pv_level + k];
    double swing = target - history_point(c, k - 1), g;
    int at;
    if (fabs(swing) < 0.05 * c[C_pf_plateau]) return;
    at = k % 2 == 1 ? S_w_gain_peak : S_w_gain_valley;
    g = st[at] + c[C_pf_gain] * (target - e) / swing;
    st[at] = py_min(py_max(g, -c[C_pb_limit]), c[C_pb_limit]);
}

/* compensate */
static void compensate(double *st, const double *meas, const double *c, double j) {
    double x, load, window, last, e, d;
    int b;
    if (j == 0.0) {
        st[S_w_half] = -1.0;
        st[S_w_load] = meas[M_load] - c[C_pf_base];
    }
    if (c[C_pf_gain] <= 0.0) return;
    x = (j - c[C_pf_up] - c[C_pf_hold]) / c[C_pf_period];
    if (x < 0.0 || x > c[C_pf_cycles]) return;
    load = st[S_w_load] + c[C_pf_alpha] * (meas[M_load] - c[C_pf_base] - st[S_w_load]);
    st[S_w_load] = load;
    window = floor(2.0 * x + 0.5);
    last = st[S_w_half];
    if (window == last) {
        e = st[S_w_extreme];
        st[S_w_extreme] = fmod(window, 2.0) == 0.0 ? py_max(e, load) : py_min(e, load);
        return;
    }
    e = st[S_w_extreme];
    if (c[C_pf_points] > 0.0) {
        if (e == e && last >= 1.0) adapt_history(st, c, (int)last - 1, e);
    } else if (e == e && last >= 2.0 && fmod(last, 2.0) == 0.0) { /* peak i ends cycle i - 1 */
        b = block_of(c, last / 2.0 - 1.0);
        d = st[S_w_dpeak + b] + c[C_pf_gain] * (c[C_pb_peak + b] - e);
        st[S_w_dpeak + b] = py_min(py_max(d, -c[C_pb_limit + b]), c[C_pb_limit + b]);
    } else if (e == e && last >= 1.0 && fmod(last, 2.0) == 1.0) {
        b = block_of(c, (last - 1.0) / 2.0);
        d = st[S_w_dvalley + b] + c[C_pf_gain] * (c[C_pb_valley + b] - e);
        st[S_w_dvalley + b] = py_min(py_max(d, -c[C_pb_limit + b]), c[C_pb_limit + b]);
    }
    st[S_w_half] = window;
    st[S_w_extreme] = load;
}

static double load_law(double *st, const double *meas, double f_d, double fdot,
                       double fdot_lead, const double *c, double *u_fb) {
    double e = f_d - meas[M_load];
    double integral = st[S_load_int];
    double v_d = fdot / c[C_l_ks];
    double r = fdot_lead / c[C_l_ks] / c[C_l_vs];
    double stribeck = c[C_l_fc] + (c[C_l_fs] - c[C_l_fc]) * exp(-r * r);
    double friction = stribeck * tanh(fdot_lead / c[C_l_fdot0]);
    double handover = st[S_f_handover] * c[C_l_decay];
    double damping, f_cmd, f_eq7, u_ff, fb;
    int saturated;
    if (fdot_lead * st[S_fdot_prev] <= 0.0 && fdot_lead != st[S_fdot_prev]) {
        handover += integral + st[S_f_friction] - friction;
        integral = 0.0;
    }
    st[S_fdot_prev] = fdot_lead;
    st[S_f_friction] = friction;
    st[S_f_handover] = handover;
    saturated = fabs(st[S_u_prev]) >= c[C_u_max] * (1.0 - 1e-9) && st[S_u_prev] * e > 0.0;
    if (!saturated) {
        integral += c[C_l_ki] * c[C_dt] * e;
        integral = py_min(py_max(integral, -c[C_l_imax]), c[C_l_imax]);
    }
    st[S_load_int] = integral;
    damping = -c[C_l_damp] * (st[S_v_hat] - v_d);
    f_cmd = f_d + friction + handover + damping + c[C_l_kp] * e + integral;
    f_eq7 = eq7_force(st[S_p_p_hat], st[S_p_n_hat], c[C_s_p], c[C_s_n], c[C_f_eq7]);
    u_ff = table(c, C_ft_u, f_cmd) + fdot * table(c, C_ft_inv_bf, f_cmd);
    fb = -table(c, C_ft_kf, f_cmd) * (f_eq7 - f_cmd);
    *u_fb = fb;
    return u_ff + fb;
}

/* ---- control/step.py:controller_step ------------------------------------------------ */
double fb_controller_step(double *st, const double *meas, const double *ref, const double *c,
                          const double *p_nom) {
    double a_hat = observe(st, meas, c, p_nom);
    double dy, dv, u_law, u_fb, umax, u;
    double mode = supervise(st, meas, ref, c, &dy, &dv);
    if (mode == FB_MODE_POSITION && st[S_mode] != FB_MODE_POSITION) {
        st[S_e_y] = st[S_y_hat] - ref[R_y_d];
        st[S_e_v] = st[S_v_hat] - ref[R_v_d];
        st[S_e_a] = a_hat - ref[R_a_d];
    }
    st[S_f_ref] = ref[R_f_d];
    if (mode == FB_MODE_FORCE && c[C_law] == FB_LAW_LOAD_CELL) {
        double f_d, fdot, fdot_lead;
        if (st[S_load_k] >= 0.0) {
            double unused;
            compensate(st, meas, c, st[S_load_k]);
            load_phase_reference(st, c, st[S_load_k], &f_d, &fdot);
            load_phase_reference(st, c, st[S_load_k] + c[C_l_lead], &unused, &fdot_lead);
        } else {
            f_d = ref[R_f_d];
            fdot = ref[R_fdot_d];
            fdot_lead = ref[R_fdot_lead];
        }
        st[S_f_ref] = f_d;
        u_law = load_law(st, meas, f_d, fdot, fdot_lead, c, &u_fb);
    } else if (mode == FB_MODE_FORCE) {
        u_law = force_law(st, ref, &u_fb);
    } else {
        st[S_load_int] = st[S_f_handover] = st[S_f_friction] = st[S_fdot_prev] = 0.0;
        u_law = position_law(st, a_hat, ref, c, dy, dv, &u_fb);
        advance_transient(st, c);
    }
    st[S_u_feedback] = u_fb;
    if (mode != st[S_mode]) {
        st[S_u_offset] = st[S_u_prev] - u_law;
        st[S_mode] = mode;
    } else {
        st[S_u_offset] *= c[C_decay];
    }
    if (mode == FB_MODE_POSITION && c[C_u_gov] > 0.0)
        u_law = govern(st, c, u_law, st[S_u_offset] + ref[R_u_ff]);
    umax = c[C_u_max];
    u = py_min(py_max(u_law + st[S_u_offset] + ref[R_u_ff], -umax), umax);
    st[S_u_law] = u_law;
    st[S_u_prev] = u;
    return u;
}

void fb_new_state(double *st) {
    int i;
    for (i = 0; i < S_SIZE; i++) st[i] = 0.0;
    st[S_approach_k] = -1.0;
    st[S_load_k] = -1.0;
    st[S_w_half] = -1.0;
}

/* ---- link/limits.py:breach ---------------------------------------------------------- */
int fb_breach(const double *limits, const double *meas, double y_d, int position_mode,
              double *value) {
    double y = meas[M_y], pp = meas[M_p_p], pn = meas[M_p_n], load = meas[M_load];
    if (!(limits[L_position_min] <= y && y <= limits[L_position_max])) {
        *value = y;
        return FB_STOP_POSITION;
    }
    if (!(pp <= limits[L_max_pressure])) {
        *value = pp;
        return FB_STOP_PRESSURE;
    }
    if (!(pn <= limits[L_max_pressure])) {
        *value = pn;
        return FB_STOP_PRESSURE;
    }
    if (load == load && load > limits[L_max_load]) {
        *value = load;
        return FB_STOP_LOAD;
    }
    if (position_mode && !(fabs(y - y_d) <= limits[L_max_following])) {
        *value = fabs(y - y_d);
        return FB_STOP_FOLLOWING;
    }
    *value = 0.0;
    return 0;
}
