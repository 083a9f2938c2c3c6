# The paper's benchmark, beaten on its own terms: the same bench, moves, force profile and
# switch into force control (at threshold_m on the forward move), every limit of the paper
# kept. Two changes, both the tool's:
# - the release back to position control at the force reference's end (force-end), before
#   the backward move leaves the structure: the paper's rule hands over a move already
#   under way from a carriage still at the structure, and the transfer transient that
#   catches it up is most of the cycle's position error;
# - a feed-forward learnt from cycle to cycle (control.learning), which takes the
#   repeatable part of what remains, primed before the run on 10 cycles of the design
#   model (the card, noise-free), so that the first cycle does not start from nothing;
# - an in-position window of 40 um at the ends of the moves: a carriage stuck within it of
#   the resting reference is pushed no more, where the paper's law would build up the
#   force until static friction lets go and the carriage slips past the end (its static
#   errors, up to 0.1 mm, are such slips).
#   fatigue-bench run brun2000-plus --out reports/plus
#   fatigue-bench run brun2000 --out reports/paper
#   fatigue-bench report reports/plus reports/paper --out reports/plus-vs-paper
# python benchmarks/beyond_paper.py prints the figures beside the goals.
extends: brun2000
name: brun2000-plus
description: "The paper's benchmark: released at the force's end, a learnt feed-forward, an in-position window"
references:
  switch:
    release: force-end
control:
  position:
    in_position_m: 4.0e-5
  learning:
    enabled: true
    gain: 0.5
    filter_hz: 10.0
    prime_cycles: 10
