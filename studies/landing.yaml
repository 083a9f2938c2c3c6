# What keeps the rigid structure's soft landing from staying under 25 N on every cycle:
# the stiction of the cylinder (static against sliding friction) and the encoder.
#   fatigue-bench sweep --study studies/landing.yaml
profile: load-control
cycles: 300
vary:
  bench.friction.static_n: [25.0, 30.0, 35.0]
  bench.sensors.position_noise_m: [0.0, 1.0e-5]
metric: contact_peak_n_max
