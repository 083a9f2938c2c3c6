"""Can the bench follow the moves? The plant run backwards (plant/inverse.py), checked by
running the plant forwards under the opening it found."""

from __future__ import annotations

import numpy as np
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked
from fatigue_bench.plant.integrator import advance
from fatigue_bench.plant.inverse import opening_along
from fatigue_bench.plant.params import X_PN, X_PP, X_Y
from fatigue_bench.plant.simulate import held_state
from fatigue_bench.profile import load_profile
from fatigue_bench.references.feasibility import PREVIEW_S, move_feasibility

from .test_profiles import run_cli


@pytest.mark.parametrize("move", ["k_forward", "k_backward"])
def test_the_opening_found_moves_the_plant_along_the_reference(move):
    prof = load_profile("brun2000")
    ref, bp = assembly.cycle_reference(prof), assembly.bench_card(prof)
    p = bp.to_array()
    k0, k1 = getattr(ref, move)
    lead = int(PREVIEW_S / ref.dt)
    y, v, a = (np.concatenate([np.full(lead, x[k0]), x[k0 : k1 + 200]])
               for x in (ref.y_d, ref.v_d, ref.a_d))  # fmt: skip
    x = held_state(bp, float(y[0]))
    u, pp, pn = np.empty(y.size), np.empty(y.size), np.empty(y.size)
    opening_along(y, v, a, p, x[X_PP], x[X_PN], ref.dt, u, pp, pn)
    err = []
    for k in range(y.size - 1):  # open loop: nothing corrects the plant but the model
        advance(x, u[k], p, ref.dt, 10)
        err.append(x[X_Y] - y[k + 1])
    # the move is 454 mm in 1.1 s; open loop through the spool's lag and the stiction
    assert np.max(np.abs(err)) < 1e-3


def test_the_opening_scales_with_the_valve_and_names_a_valve_too_small():
    base = load_profile("brun2000")

    def needed(c):
        prof = apply_checked(base, {"bench.valve.c_max_m3_s_pa": c}, "test")
        return move_feasibility(assembly.cycle_reference(prof), assembly.bench_card(prof))

    card, half = needed(1e-8), needed(5e-9)
    assert card.follows and 0.3 < card.share < 0.8
    assert half.u_needed_v / card.u_needed_v == pytest.approx(2.0, rel=0.02)  # flow ~ C u
    assert not half.follows and "cannot follow" in half.text()


def test_design_and_run_name_a_plant_that_cannot_follow(tmp_path, capsys):
    weak = ["--set", "bench.valve.c_max_m3_s_pa=5e-9"]
    card = tmp_path / "weak.yaml"
    card.write_text("extends: brun2000\nname: weak\nbench:\n  valve:\n    c_max_m3_s_pa: 5.0e-9\n")
    code, text = run_cli(["design", str(card)], capsys)
    assert code == 0 and "Valve: The valve cannot follow the moves" in text, text
    code, text = run_cli(["design", "brun2000"], capsys)
    assert code == 0 and "Valve: Following the moves exactly takes at most" in text, text
    out = tmp_path / "run"
    code, text = run_cli(["run", "smoke", "--cycles", "1", "--out", str(out), "--no-report",
                          *weak], capsys)  # fmt: skip
    assert "note: the valve cannot follow the moves" in text, text


def test_validate_names_the_valve_only_when_asked(tmp_path, capsys):
    """``validate`` stays quick (no compiled plant); ``validate --valve`` runs the same check
    as ``run`` and names a valve that cannot follow the moves, or one with little headroom."""
    card = tmp_path / "weak.yaml"
    card.write_text("extends: brun2000\nname: weak\nbench:\n  valve:\n    c_max_m3_s_pa: 5.0e-9\n")
    code, text = run_cli(["validate", str(card)], capsys)
    assert code == 0 and "valve opening" not in text, text
    code, text = run_cli(["validate", str(card), "--valve"], capsys)
    assert code == 0 and "note: the valve cannot follow the moves" in text, text
    assert "(on the card, bench:)" in text, text
    code, text = run_cli(["validate", "brun2000", "--valve"], capsys)
    assert code == 0 and "valve opening" not in text, text  # well within it: nothing to say
