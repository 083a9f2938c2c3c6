"""Acceptance limits said in shares of the plateau, made absolute for the profile at hand.

``within_pct`` and ``max_pct`` of a limit on one of the load's statistics become its min
and max of the profile's own plateau (``references.force.plateau_n``) every time the
profile is validated: a profile that extends another with another plateau, or a ``--set``
of the plateau, keeps the shares.
"""

from __future__ import annotations

#: the statistics a limit may give in % of the plateau (the load's, in newtons)
PLATEAU_RELATIVE = ("force_peak_n", "load_mae_n", "load_max_err_n", "contact_peak_n",
                    "force_mae_n", "force_max_err_n")  # fmt: skip
DEFAULT_PLATEAU_N = 250.0


def _get(node, key):
    return node.get(key) if isinstance(node, dict) else getattr(node, key, None)


def resolve_relative(data):
    """``data`` (a profile's mapping, before validation) with every share of the plateau
    turned into min and max; anything else is left for the schema to judge."""
    if not isinstance(data, dict) or not isinstance(data.get("acceptance"), dict):
        return data
    plateau = _get(_get(data.get("references"), "force"), "plateau_n")
    plateau = DEFAULT_PLATEAU_N if plateau is None else plateau
    if not isinstance(plateau, (int, float)):
        return data  # the plateau's own error is said where it is
    acc = {}
    for name, lim in data["acceptance"].items():
        if isinstance(lim, dict) and name in PLATEAU_RELATIVE:
            lim = dict(lim)
            pct = lim.get("within_pct")
            if isinstance(pct, (int, float)):
                lim["min"] = plateau * (100 - pct) / 100
                lim["max"] = plateau * (100 + pct) / 100
            top = lim.get("max_pct")
            if isinstance(top, (int, float)):
                lim["max"] = plateau * top / 100
        acc[name] = lim
    return {**data, "acceptance": acc}
