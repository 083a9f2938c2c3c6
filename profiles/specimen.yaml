# A load-controlled fatigue test: the paper's cycle pressed on a compliant specimen, the
# load measured by the load cell and controlled on it. The carriage lands softly (it creeps
# on to the specimen from the end of the move and the load ramp starts at the sensed
# contact), and every cycle is judged on the load the specimen felt.
extends: brun2000
name: specimen
description: "A 200 kN/m specimen, landed softly and load-controlled: the load the specimen feels is judged"
bench:
  structure:
    kind: specimen
    position_m: 0.2272
    stiffness_n_m: 2.0e5
    damping_n_s_m: 200.0
references:
  force:
    wait_s: 1.0            # the landing may take up to this long after the threshold
  switch:
    strategy: soft-landing
    approach_speed_m_s: 0.0005
    approach_lead_m: 1.0e-5
    contact_detect_n: 5.0
control:
  force:
    feedback: load-cell
    bandwidth_hz: 80       # the inner (pressure) force loop, faster than the specimen's 17 Hz mode
    # the integral's slow pole: faster wears a stuck carriage's error away sooner, but the
    # carriage then slips past the plateau more often (1000 cycles: 4 Hz, a load MAE of
    # 1.34 N and 270 cycles whose measured peak is over 0.8 % of the plateau; 2 Hz, 1.62 N
    # and 14; 1.14 Hz, what K_i = 2 pi 4 gave before the pole was placed, 1.97 N and 1)
    load_bandwidth_hz: 2
    load_proportional: 2.5
    load_damping_n_s_m: 2000
campaign:
  worst_statistic: load_max_err_n   # the cycle whose load strayed furthest is traced
acceptance:
  # the load on the specimen, relative to the plateau (the test's criterion): a profile
  # that extends this one with another plateau keeps these shares of its own
  load_mae_n: {max_pct: 1}
  load_max_err_n: {max_pct: 5}      # the landing included
  contact_peak_n: {max_pct: 5}
  force_peak_n: {within_pct: 2}     # the peak load within 2 % of the plateau
  # the paper's limits on the pressure-estimated force (Eq. 7) do not judge a load-
  # controlled test: the friction the load loop compensates is between the two
  force_mae_n: null
  force_max_err_n: null
