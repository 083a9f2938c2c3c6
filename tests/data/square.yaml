# Square load cycles with 50 ms edges, then triangles (tests/test_waveforms.py, and the C
# step's vectors: each shape's branch of the load phase).
extends: sine
name: square
references:
  force:
    waveform: {shape: square, frequency_hz: 2.0, cycles: 4, min_n: 50.0, r_ratio: null, edge_s: 0.05}
