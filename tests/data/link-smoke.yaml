# The smoke run over the hardware link, in tests: the margins a shared 2-core machine
# holds. Its virtual CPUs are stalled for tens of ms now and then, longer than the
# bundled 50 ms link timeout allows; how well the link keeps time is measured in
# benchmarks/link_timing.py, not asserted here.
extends: smoke
name: link-smoke
safety: {link_timeout_s: 0.5}
