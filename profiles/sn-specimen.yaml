# A specimen of an S-N study (studies/sn-curve.yaml): the ageing specimen, tested to its
# failure or to a run-out at 500 cycles. The study varies the plateau up to 300 N, so
# the load is judged against 1 % and 5 % of that (not 250 N), and the peak load by the
# load statistics, not by bounds around 250 N.
extends: ageing-specimen
name: sn-specimen
description: "An S-N study's specimen: the ageing specimen to failure, or a run-out at 500 cycles"
specimen:
  id: "SN"
  area_mm2: 2.5            # a 1 x 2.5 mm coupon: 250 N is 100 MPa
  geometry: {type: "simulated flat coupon", width_mm: 2.5, thickness_mm: 1.0, kt: 1.0}
  runout_cycles: 500
campaign:
  cycles: 500
  trace_every: 200
acceptance:
  load_mae_n: {max: 3.5}        # about 1 % of the top level
  load_max_err_n: {max: 17.5}   # 5 %
  contact_peak_n: {max: 17.5}   # 5 %
  force_peak_n: null
