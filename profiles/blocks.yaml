# A two-level block programme: the specimen landed on softly, ramped to 250 N, then five
# sine load cycles between 250 N and 25 N and five between 150 N and 15 N (R = 0.1 both),
# twice over, at 1 Hz, before each release. Each block keeps its own peak-valley
# compensation: met again, a block starts from what it learnt (docs/user-guide.md, "Loads
# a lab runs"). The peaks and valleys are judged from each block's fifth load cycle on,
# in % of the block's own range.
extends: sine
name: blocks
description: "A two-level block programme (250-25 N and 150-15 N, 5 sine load cycles each, twice, 1 Hz) per landing"
references:
  force:
    waveform:
      cycles: null
      r_ratio: null
      repeat: 2
      blocks:
        - {cycles: 5, max_n: 250, r_ratio: 0.1}
        - {cycles: 5, max_n: 150, r_ratio: 0.1}
campaign:
  cycles: 20
  worst_statistic: peak_settled_err_pct
acceptance:
  peak_err_pct: null                  # a block's first load cycles settle its levels
  valley_err_pct: null
  peak_settled_err_pct: {max: 1.5}    # from each block's fifth load cycle: the ripple, +-2 N
  valley_settled_err_pct: {max: 1.5}
