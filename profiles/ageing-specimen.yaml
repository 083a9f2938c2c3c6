# A fatigue test to failure: the paper's cycle on a compliant specimen whose stiffness
# falls with accumulated damage (Kachanov's law, plant/specimen.py). The test ends
# when the measured stiffness is down to half that of cycle 1.
extends: specimen
name: ageing-specimen
description: "Fatigue to failure: a 200 kN/m specimen that loses stiffness, until half is gone"
bench:
  structure:
    damage:
      enabled: true
      reference_force_n: 250.0
      reference_cycles: 600
      exponent: 3.0
      failure_stiffness_ratio: 0.5
      failure_load_ratio: 0.2
specimen:
  id: "AGE-001"
  material: "simulated: Kachanov damage on a 200 kN/m spring"
  environment: "simulated bench, no temperature effect"
  failure_criterion: "stiffness down to 50 % of cycle 1's, or the peak load below 20 % of the plateau"
  # Basquin's curve of the life to the failure criterion, Miner's sum is taken against it:
  # the damage law accelerates as the section is lost, so a 250 N peak from no load (a
  # 125 N amplitude at R = 0) halves the stiffness after N_ref (1 - 0.5^4) / 4 = 140.6
  # cycles, not N_ref = 600 (plant/specimen.py: cycles_to_failure); exponent 3 as the law's
  sn_curve: {amplitude_n: 125.0, cycles: 140.6, exponent: 3.0, r_ratio: 0.0}
control:
  force:
    # the specimen loses half its stiffness before it fails: the load loop takes the
    # stiffness each cycle measured (docs/load-control.md, "A specimen that softens")
    follow_stiffness: true
campaign:
  cycles: 2000
  trace_every: 50
