# The paper's benchmark on a bench whose valve gives a quarter less flow than the default
# card (a plant of the robustness study's spread, designed on what was identified): the
# catch-up at the release asks more than the valve has, and the position law's governor
# holds the command at its limit, the reference giving way (tests/test_control.py, and
# the C step's vectors: that branch).
extends: brun2000
name: governed
bench:
  valve:
    c_max_m3_s_pa: 7.6e-9
campaign:
  cycles: 2
