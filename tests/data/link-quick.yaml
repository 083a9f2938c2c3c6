# The smoke run over the hardware link, in tests, with shorter rests, ramps and plateau:
# the same stroke and move as link-smoke.yaml, so that a cycle takes 3.5 s of real time
# instead of 5.4 s (the paper's figures hold with their margins: position MAE 0.55-0.60
# mm against 1.6, force max error 6.8-7.5 N against 14, no saturation). The link's timing
# benchmarks run link-smoke.yaml, the paper's whole cycle.
extends: link-smoke.yaml
name: link-quick
references:
  position: {rest_before_s: 0.2, rest_after_s: 0.2}
  force: {wait_s: 0.1, ramp_up_s: 0.3, hold_s: 0.2, ramp_down_s: 0.3}
