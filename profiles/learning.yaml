# The paper's benchmark with cycle-to-cycle learning on (control/learning.py).
#   fatigue-bench run learning --cycles 50 --out reports/learning
#   fatigue-bench run brun2000 --cycles 50 --out reports/plain
#   fatigue-bench report reports/learning reports/plain --out reports/learning-vs-plain
extends: brun2000
name: learning
description: "The paper's benchmark with a feed-forward learnt from cycle to cycle"
control:
  learning:
    enabled: true
    gain: 0.5
    filter_hz: 10.0
