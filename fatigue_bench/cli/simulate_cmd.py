"""``simulate``: open-loop response of the bench to a voltage sequence (plant issue)."""
