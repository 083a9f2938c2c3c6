# An S-N (Woehler) study on the simulated bench: four load levels, six specimens each,
# every specimen's life dispersed log-normally (the damage law's reference_cycles, a
# standard deviation of 0.2 in ln N), each tested to failure or to a run-out at 500
# cycles (most of the lowest level runs out). The report fits the curve by ASTM E739
# and by maximum likelihood with the run-outs censored, and draws it against the damage
# law's own curve.
#   fatigue-bench sweep --study studies/sn-curve.yaml
profile: sn-specimen
cycles: 500
vary:
  references.force.plateau_n: [150, 200, 250, 300]
disperse:
  bench.structure.damage.reference_cycles: "lognormal(0.2)"
samples: 6
seed: 17
metric: load_mae_n_mean
