# A variable-amplitude test: the specimen landed on softly, ramped to 250 N, then the next
# 20 turning points of a 10,000-point history (histories/va-10000.csv, 10-250 N about a
# mean of 130 N, written by benchmarks/make_history.py) at one load cycle a second,
# before each release: 500 approaches run the whole history once. Each cycle is judged
# on its turning points (in % of the history's 240 N range) and on the rainflow damage of
# the load the specimen felt against the commanded history's (m = 5).
extends: sine
name: history
description: "A 10,000-point variable-amplitude history (10-250 N), 20 turning points per landing at 1 Hz"
references:
  force:
    waveform:
      cycles: null
      r_ratio: null
      compensation: {gain: 0.03}   # the share of each swing, learnt from every turning point
      history: {file: histories/va-10000.csv, per_approach: 20, damage_exponent: 5}
campaign:
  cycles: 500
  worst_statistic: history_damage_err_pct
acceptance:
  peak_err_pct: {max: 1.5}
  valley_err_pct: {max: 1.5}
  history_damage_err_pct: {min: -15, max: 15}   # 10 load cycles at m = 5: the worst of 500 approaches +9.2 %
