"""Checks across keys of a profile that the schema alone cannot state."""

from __future__ import annotations

from .schema import Profile


def check_campaign(profile: Profile) -> list[tuple[str, str]]:
    out = []
    for i, cyc in enumerate(profile.campaign.trace_cycles):
        if cyc > profile.campaign.cycles:
            out.append(
                (
                    f"campaign.trace_cycles.{i}",
                    f"cycle {cyc} is beyond the campaign's {profile.campaign.cycles} cycles",
                )
            )
    return out
