"""The real-time link to a bench's I/O controller (docs/hardware-link.md): frames, the
emulator that serves the simulated bench behind it, and the host side of a campaign."""
