# A classic force-controlled fatigue test: the specimen landed on softly once, then sine
# load cycles between 250 N and 25 N (R = 0.1) at 1 Hz without a release until the end.
# Each campaign cycle is a segment of 100 load cycles (a journal entry, a row of the
# table): the first lands and runs the first segment, the last runs the last segment and
# releases, and the peak-valley compensation runs on through all of them (docs/user-
# guide.md, "A test that stays in contact"). 100 segments: 10,000 load cycles.
extends: sine
name: in-contact
description: "10,000 sine load cycles at R = 0.1 (25-250 N, 1 Hz) in one contact, in segments of 100"
references:
  force:
    waveform: {cycles: 100}
campaign:
  cycles: 100
  in_contact: true
