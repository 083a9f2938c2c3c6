# A specimen of an S-N study (studies/sn-curve.yaml): the ageing specimen, tested to its
# failure or to a run-out at 500 cycles. The study varies the plateau, so the peak load
# is judged by the load statistics relative to it, not by bounds around 250 N.
extends: ageing-specimen
name: sn-specimen
description: "An S-N study's specimen: the ageing specimen to failure, or a run-out at 500 cycles"
specimen:
  id: "SN"
  area_mm2: 2.5            # a 1 x 2.5 mm coupon: 250 N is 100 MPa
  runout_cycles: 500
campaign:
  cycles: 500
  trace_every: 200
acceptance:
  force_peak_n: null
