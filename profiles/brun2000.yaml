# The paper's benchmark (Brun, Thomasset, Scavarda), on the default bench card of docs/bench.md.
name: brun2000
description: "Paper benchmark: -227 -> +227 mm move, 250 N plateau on a rigid structure, 1000 cycles"

bench:
  stroke_m: 0.5
  mass_kg: 17.0
  bore_m: 0.040
  rod_m: 0.016
  supply_pressure_pa: 7.0e5
  structure:
    kind: rigid
    position_m: 0.2272
    stiffness_n_m: 5.0e7
    damping_n_s_m: 2.0e3

references:
  position:
    start_m: -0.227
    end_m: 0.227
    v_max_m_s: 0.48
    a_max_m_s2: 5.8
    rest_before_s: 0.7
    rest_after_s: 0.6
  force:
    wait_s: 0.4
    ramp_up_s: 0.5
    hold_s: 0.5
    ramp_down_s: 0.5
    plateau_n: 250.0
  switch:
    strategy: desired-position
    # The paper: best results for thresholds "equal or higher to +226.5 mm" (its one tuning
    # parameter). At 226.5 mm the reference is still decelerating the carriage (-12.6 N of
    # pneumatic force against F_d = 0 at the switch); at 226.8 mm that force is near zero.
    # `fatigue-bench sweep --study studies/threshold.yaml` shows the whole range.
    threshold_m: 0.2268

control:
  sample_period_s: 0.001
  # one RK4 step a period in free motion; the contacts, stick and slip and the pressure
  # equations refine their own steps (docs/bench.md, "Integration")
  substeps: 1

campaign:
  cycles: 1000
  seed: 2000

# The paper's measured results (docs/bench.md section 5): every cycle must reach them.
acceptance:
  pos_mae_mm: {max: 1.6}
  static_err_fwd_mm: {min: -0.6, max: 0.6}
  static_err_bwd_mm: {min: -0.6, max: 0.6}
  force_mae_n: {max: 3.5}
  force_max_err_n: {max: 14.0}
  u_sat_frac: {max: 0.0}
  # on a real-time link (judged on a bench run only): at most 0.1 % of a cycle's 5400
  # samples without their command in time, or never received
  late_commands: {max: 5}
  lost_frames: {max: 5}
