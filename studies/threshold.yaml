# The paper's tuning finding, on the simulated bench: sweep the switch threshold around
# +226.5 mm (the paper: best results for thresholds "equal or higher to +226.5 mm").
#   fatigue-bench sweep --study studies/threshold.yaml
profile: brun2000
cycles: 20
vary:
  references.switch.threshold_m: "0.2260:0.2270:0.0001"
metric: force_max_err_n_max
