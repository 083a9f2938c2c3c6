# A variable-amplitude history at 2 Hz for the tests: twelve turning points from the
# file beside this one, eight each approach (the compiled step and the C step are held
# bit for bit on it; tests/test_waveforms.py runs it).
extends: sine
name: history-test
references:
  force:
    waveform:
      frequency_hz: 2.0
      cycles: null
      r_ratio: null
      compensation: {gain: 0.2}
      history: {file: history.csv, per_approach: 8}
