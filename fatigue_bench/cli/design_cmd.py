"""``design``: the linearised model and the controller gains (filled in by the plant issue)."""
