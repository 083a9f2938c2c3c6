# Robustness: the paper's benchmark (brun2000, and brun2000-plus) and the load-controlled
# specimen test (specimen) on 60 benches that differ from the card their controller knows, each run
# twice: designed on the nominal card (bench:), and designed on what an identification
# of that very bench found (fatigue-bench identify, run first into <variant>-identify/;
# the test's move end and switching threshold follow the structure found). brun2000-plus
# (the paper's cycle with the tool's release at the force's end, a learnt feed-forward
# and an in-position window) meets the same plants as the paper's method.
#
# Every plant is drawn around the default card: +-20 % on the mass, the viscous, Coulomb
# and static friction, the valve's conductance, both leaks and both dead volumes; +-50 %
# on the structure's stiffness; +-2 mm on its position. Every profile and design meets
# the same 60 plants. A draw whose static friction falls below its Coulomb friction is
# no bench: it is counted apart as invalid. A plant whose valve cannot follow the moves
# on any design (found before the run on its identified card) is counted apart too.
#
#   fatigue-bench sweep --study studies/robustness.yaml
#
# The report (and the terminal) give, for each profile and design, the share of the
# plants that meet the profile's acceptance limits and the distribution of the key
# statistics; python benchmarks/identification.py --robustness SWEEP_DIR prints the
# goals beside them.
profile: brun2000
cycles: 20
vary:
  profile: [brun2000, brun2000-plus, specimen]
  design: [card, identified]
disperse:
  plant.mass_kg: "+-20%"
  plant.friction.viscous_n_s_m: "+-20%"
  plant.friction.coulomb_n: "+-20%"
  plant.friction.static_n: "+-20%"
  plant.valve.c_max_m3_s_pa: "+-20%"
  plant.valve.c_leak_in_m3_s_pa: "+-20%"
  plant.valve.c_leak_out_m3_s_pa: "+-20%"
  plant.dead_volume_p_m3: "+-20%"
  plant.dead_volume_n_m3: "+-20%"
  plant.structure.stiffness_n_m: "+-50%"
  plant.structure.position_m: "+-0.002"
samples: 60
seed: 2028
metric: pos_mae_mm_max
