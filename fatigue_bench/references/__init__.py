"""Reference generation: the jerk-limited move, the force profile, the cycle schedule."""
