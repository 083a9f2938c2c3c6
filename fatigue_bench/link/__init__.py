"""The hardware link's host side and its shared format: frames, MAC, jobs, limits."""
