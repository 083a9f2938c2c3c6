# A soft landing on a bench whose sliding friction is nearly its static friction (29.2 N
# against 30.7 N, a plant of the robustness study): the carriage comes to rest past the
# move's end, pushed below the sliding friction, and the creep starts from it rather than
# pulling it back (tests/test_control.py, and the C step's vectors: that branch).
extends: load-control
name: landing-past
bench:
  mass_kg: 17.1
  friction:
    viscous_n_s_m: 83.5
    coulomb_n: 29.16
    static_n: 30.72
  structure:
    position_m: 0.22592
references:
  position:
    end_m: 0.22572
  switch:
    threshold_m: 0.22571
campaign:
  cycles: 2
