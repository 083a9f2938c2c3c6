"""The simulated bench: the backend, its compiled cycle kernel, the compile ahead, and the
plant side the emulator serves."""
