# A constant-amplitude fatigue test: the specimen landed on softly, ramped to 250 N, then
# ten sine load cycles between 250 N and 25 N (R = 0.1) at 1 Hz before each release. The
# peak-valley compensation moves the commanded peak and valley until the measured ones
# meet their targets (docs/user-guide.md, "Loads a lab runs"). Each cycle is judged on
# its load cycles' peaks and valleys, in % of the 225 N range.
extends: specimen
name: sine
description: "Ten sine load cycles at R = 0.1 (25-250 N, 1 Hz) per landing, peak-valley compensated"
references:
  force:
    hold_s: 0.2
    waveform: {shape: sine, frequency_hz: 1.0, cycles: 10, r_ratio: 0.1}
control:
  force:
    # the integral's slow pole, 4 / 3.5 Hz (K_i = 2 pi f (1 + K_p) = 2 pi 4 1/s, as before
    # the pole was placed): a load that never rests hands its integral over at every turn,
    # and a faster one costs the peaks (at 4 Hz, 30 cycles: the peaks' miss 0.58 % of the
    # range on average, against 0.52 % here)
    load_bandwidth_hz: 1.1428571428571428
campaign:
  cycles: 20
  worst_statistic: peak_err_pct   # the cycle whose peaks strayed furthest is traced
acceptance:
  load_mae_n: null          # a load that moves this fast lags its reference: the peaks judge
  load_max_err_n: null
  force_peak_n: null
  peak_err_pct: {max: 1.5}    # the load loop's ripple on this card, +-2 N: see the user guide
  valley_err_pct: {max: 1.5}
