"""The simulated electropneumatic bench: parameters, compiled model, sensors, linear models."""
