"""The accuracy-versus-cost study in its quick mode (python -m tmps.tools.study --quick, a few minutes):
it runs, writes its table, plot and record, and errors fall as l0 falls.

Where the answer is analytical (still tank: rho g (H - z); channel: the series solution) the error
itself must fall over the quick levels, 20, 10 and 5 mm (the channel: 1, 0.5, 0.25 mm). For the
channel it goes on falling at first order (docs/validation.md); the still tank's stops below 5 mm, where the
layers next to the bed alternate by up to 24% of rho g H (docs/validation.md), which the quick levels do not
reach. The dam-break front is compared with an experiment that the converged scheme leads by
about 11% (docs/validation.md, dam break), so its error against the experiment need not fall; there the front
must change less from 10 to 5 mm than from 20 to 10 mm.
"""
import json

import numpy as np
import pytest

from conftest import run_module
from tmps.tools.effect_costs import VARIANTS

pytestmark = pytest.mark.slow  # the quick accuracy-versus-cost study: a sweep of fresh processes


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    done = run_module("tmps.tools.study", "--quick", "--out", out, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return out, json.loads((out / "study.json").read_text())


def levels(record, problem):
    return [r for r in record["rows"][problem] if r["knob"] == "l0"]


def test_writes_table_plot_and_record(study):
    out, record = study
    table = (out / "accuracy_cost.md").read_text()
    for heading in ("Still tank", "Dam-break surge front", "Poiseuille", "Drop flume", "The cost of each effect"):
        assert heading in table
    png = (out / "accuracy_cost.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    for rows in record["rows"].values():
        for r in rows:
            assert r["status"].startswith("finished"), r
            assert r["wall_s"] > 0 and r["particle_steps_per_s"] > 0 and r["peak_memory_MiB"] > 50
            assert r["fluid_particles"] > 0


@pytest.mark.parametrize("problem", ["still_tank", "channel"])
def test_analytical_errors_fall_over_the_quick_levels(study, problem):
    _, record = study
    errors = [r["error"] for r in levels(record, problem)]
    assert len(errors) == 3 and all(np.diff(errors) < 0), errors
    assert record["orders"][problem] > 0.5


def test_dam_break_front_changes_less_at_each_quick_level(study):
    _, record = study
    z = [np.array(r["front_Z"]) for r in levels(record, "dam_break")]
    assert np.abs(z[2] - z[1]).max() < np.abs(z[1] - z[0]).max()


def test_flume_balances_its_discharge_and_costs_are_measured(study):
    _, record = study
    q = record["flume"]["q_out_m2s"]
    # at 25 mm the inflow is two particles deep and 2 s of outflow are some 130 particles: the balance
    # there is -5 to -8% by round-off alone (the step before the neighbour lists: within 5% on
    # one machine, -7.5% on an AMD EPYC); it must improve with resolution
    assert q["errors"][1] < q["errors"][0] and q["errors"][1] < 0.05, q
    assert all(v is not None for v in record["flume"]["h_out_m"]["values"])
    costs = {c["effect"]: c for c in record["effect_costs"]["costs"]}
    # every effect measured; the quick mode's single round of 300 steps of 0.5 ms is within the
    # machine's drift, so the sign of a cost is the command's figure, not the test's (that the collision
    # model and the smoothing launch their own neighbour pass is tests/test_effects.py's)
    assert len(costs) == len(VARIANTS) - 1 and all(np.isfinite(c["cost_ms_per_step"]) for c in costs.values())


def test_unknown_problem_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "study"
    done = run_module("tmps.tools.study", "--problems", "tank", "--out", out, timeout=120)
    assert done.returncode == 2
    assert "--problems" in done.stderr and "still_tank" in done.stderr
    assert not out.exists()
