# The paper's cycle on the rigid structure with load control: the carriage creeps on to the
# structure from the end of the move, the load ramp starts at the sensed contact, and the
# force loop closes on the load cell. The impact the paper's switch makes (300-500 N peaks)
# is gone; every cycle is judged on the load the structure felt and on the paper's position
# figures.
extends: brun2000
name: load-control
description: "The paper's cycle on the rigid structure, landed softly and load-controlled on the load cell"
references:
  force:
    wait_s: 1.0
  switch:
    strategy: soft-landing
    # the creep begins where the move ends (an encoder count short of it), on a carriage
    # the move has brought to rest, not 0.2 mm before it as the paper's switch (brun2000's
    # threshold): there the creep and its pressure filter took over the move's last braking
    threshold_m: 0.22699
    approach_speed_m_s: 0.0005
    approach_lead_m: 1.0e-5
    contact_detect_n: 5.0
control:
  force:
    feedback: load-cell
    load_bandwidth_hz: 6
    load_proportional: 0.0   # a stiff wall's own mode is far above the force loop: no P
    # at a rigid wall the carriage cannot move: damping on its velocity estimate only turns
    # that estimate's noise into a pneumatic force that ratchets the load up through static
    # friction (2000 N s/m: the peak load more than 2 % above the plateau on 53 of 1000 cycles)
    load_damping_n_s_m: 500
  observer:
    # creeping on to the wall, the chambers' model carries the pressures: the net force
    # that drives a creep is a newton or two, below the transducers' noise on it
    approach_pressure_filter_hz: 0.5
campaign:
  worst_statistic: load_max_err_n   # the cycle whose load strayed furthest is traced
acceptance:
  load_mae_n: {max: 5.0}        # 2 % of the 250 N plateau
  load_max_err_n: {max: 25.0}   # 10 %, the landing included
  contact_peak_n: {max: 25.0}   # 10 %
  force_mae_n: null
  force_max_err_n: null
