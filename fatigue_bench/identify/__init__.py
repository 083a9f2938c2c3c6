"""Identification: an experiment on the bench, the model's parameters fitted to what it
measured, each with its interval, and a card to design on (``fatigue-bench identify``)."""
