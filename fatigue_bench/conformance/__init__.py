"""``fatigue-bench conformance``: any device implementation driven through every
obligation of docs/hardware-link.md, one probe each, from the host's side of the wire."""
