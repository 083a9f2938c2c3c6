# The paper's benchmark, beaten on its own terms: the same bench, moves, force profile and
# switch into force control (at threshold_m on the forward move), every limit of the paper
# kept. Two changes, both the tool's:
# - the release back to position control at the force reference's end (force-end), before
#   the backward move leaves the structure: the paper's rule hands over a move already
#   under way from a carriage still at the structure, and the transfer transient that
#   catches it up is most of the cycle's position error;
# - a feed-forward learnt from cycle to cycle (control.learning), which takes the
#   repeatable part of what remains.
#   fatigue-bench run brun2000-plus --out reports/plus
#   fatigue-bench run brun2000 --out reports/paper
#   fatigue-bench report reports/plus reports/paper --out reports/plus-vs-paper
# python benchmarks/beyond_paper.py prints the figures beside the goals.
extends: brun2000
name: brun2000-plus
description: "The paper's benchmark with a release at the force's end and a learnt feed-forward"
references:
  switch:
    release: force-end
control:
  learning:
    enabled: true
    gain: 0.5
    filter_hz: 10.0
