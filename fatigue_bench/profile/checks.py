"""Checks across keys of a profile that the schema alone cannot state."""

from __future__ import annotations

from pydantic import ValidationError

from .schema import Profile


def check_plant_card(profile: Profile) -> list[tuple[str, str]]:
    """``plant:`` laid over ``bench:`` must be a bench too (static friction at least
    Coulomb's, a rod thinner than the bore, ...)."""
    try:
        profile.true_bench()
    except ValidationError as exc:
        return [
            (
                ".".join(["plant", *map(str, e["loc"])]),
                e["msg"].removeprefix("Value error, ")
                + " (in the plant: bench: with plant: laid over it; a key plant: does not "
                "state is the card's)",
            )
            for e in exc.errors()
        ]
    return []


def check_campaign(profile: Profile) -> list[tuple[str, str]]:
    out = check_plant_card(profile)
    for i, cyc in enumerate(profile.campaign.trace_cycles):
        if cyc > profile.campaign.cycles:
            out.append(
                (
                    f"campaign.trace_cycles.{i}",
                    f"cycle {cyc} is beyond the campaign's {profile.campaign.cycles} cycles",
                )
            )
    return out
