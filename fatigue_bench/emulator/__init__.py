"""The device side of the hardware link: the emulated bench, its sessions, and the
device-executed jobs."""
