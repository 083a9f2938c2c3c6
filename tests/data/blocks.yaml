# A block programme at 2 Hz for the tests: two levels, three load cycles each, twice per
# landing (the compiled step and the C step are held bit for bit on it).
extends: sine
name: blocks-test
references:
  force:
    waveform:
      frequency_hz: 2.0
      cycles: null
      r_ratio: null
      repeat: 2
      blocks:
        - {cycles: 3, max_n: 250, r_ratio: 0.1}
        - {cycles: 3, max_n: 150, min_n: 15}
