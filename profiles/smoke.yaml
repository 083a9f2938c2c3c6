# CI smoke run: the paper's benchmark on the same bench, 3 cycles.
extends: brun2000
name: smoke
description: "The paper's benchmark, 3 cycles: a seconds-long check for CI"
campaign:
  cycles: 3
