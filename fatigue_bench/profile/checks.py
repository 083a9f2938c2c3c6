"""Checks across keys of a profile that the schema alone cannot state."""

from __future__ import annotations

from pydantic import ValidationError

from .schema import PLATEAU_RELATIVE, Profile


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
    return out + _relative_limits(profile)


def _relative_limits(profile: Profile) -> list[tuple[str, str]]:
    """A limit in % of the plateau on a statistic that is not the load's means nothing."""
    out = []
    for name, lim in profile.acceptance.items():
        for key in ("within_pct", "max_pct"):
            if getattr(lim, key) is not None and name not in PLATEAU_RELATIVE:
                out.append((f"acceptance.{name}.{key}",
                            f"{key} is % of the plateau: it judges the load's statistics "
                            f"only ({', '.join(PLATEAU_RELATIVE)}); give min or max for "
                            f"{name}"))  # fmt: skip
    return out
