# Triangle load cycles (tests/test_waveforms.py, and the C step's vectors).
extends: sine
name: triangle
references:
  force:
    waveform: {shape: triangle, frequency_hz: 1.0, cycles: 3, amplitude_n: 100.0, r_ratio: null}
