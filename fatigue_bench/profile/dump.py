"""A profile as the YAML a run folder keeps and ``show`` prints: every default filled in,
of ``plant:`` the keys it states, a history's turning points on as few lines as fit."""

from __future__ import annotations

import yaml

from .loader import plain
from .schema import Profile


class _FlowList(list):
    """A list dumped on as few lines as the width takes (a history's turning points)."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    _FlowList, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


def dump_profile(profile: Profile) -> str:
    """The fully resolved profile as YAML (every default filled in; of ``plant:``, the
    keys it states; a history's turning points in flow style, a line holds many)."""
    data = plain(profile)
    h = (data["references"]["force"].get("waveform") or {}).get("history")
    if h and h.get("points_n"):
        h["points_n"] = _FlowList(h["points_n"])
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=100)
