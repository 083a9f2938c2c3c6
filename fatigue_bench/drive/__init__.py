"""What every host loop shares, whatever it drives: the safety limits on the sensed
signals, the homing move, and the sample-level driver tier (:mod:`.sampleio`, run by
:mod:`.loop`) for a lab's DAQ driven from the host."""
