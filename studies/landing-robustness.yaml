# The rigid structure's soft landing (load-control) on the 60 benches of the robustness
# study (studies/robustness.yaml: the same draws, the same seed), designed on the nominal
# card and on each plant's identification (run first into <variant>-identify/).
#   fatigue-bench sweep --study studies/landing-robustness.yaml
# The goals of the landing are judged on every cycle: every landing at most 25 N, the
# load MAE at most 1 % of the plateau, the peak load within 2 %.
profile: load-control
cycles: 100
vary:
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
