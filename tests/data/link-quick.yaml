# The smoke run over the hardware link, in tests, with shorter rests: the same move and
# force ramps as link-smoke.yaml, its rests and plateau shortened, so that a cycle takes
# 4.3 s of real time instead of 5.4 s. The link's timing benchmarks run link-smoke.yaml.
extends: link-smoke.yaml
name: link-quick
references:
  position: {rest_before_s: 0.3, rest_after_s: 0.3}
  force: {wait_s: 0.2, hold_s: 0.3}
