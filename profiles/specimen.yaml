# The paper's cycle pressed on a compliant specimen instead of the rigid structure.
extends: brun2000
name: specimen
description: "The paper's cycle on a compliant specimen (200 kN/m, 1.25 mm deflection at 250 N)"
bench:
  structure:
    kind: specimen
    position_m: 0.2272
    stiffness_n_m: 2.0e5
    damping_n_s_m: 200.0
