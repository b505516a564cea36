"""The accuracy-versus-cost study in its quick mode (python -m tmps.tools.study --quick, without the
flume and the effect costs): it runs, writes its table, plot and record, and errors fall as l0 falls.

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

pytestmark = pytest.mark.slow  # the quick accuracy-versus-cost study: a sweep of fresh processes


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    # the flume's points (20 s of flume at two spacings) and the effect costs (every effect compiled)
    # are the study command's: here the three problems with analytical or measured answers
    done = run_module("tmps.tools.study", "--quick", "--problems", "still_tank,dam_break,channel", "--no-costs",
                      "--out", out, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return out, json.loads((out / "study.json").read_text())


def levels(record, problem):
    return [r for r in record["rows"][problem] if r["knob"] == "l0"]


def test_writes_table_plot_and_record(study):
    out, record = study
    table = (out / "accuracy_cost.md").read_text()
    for heading in ("Still tank", "Dam-break surge front", "Poiseuille"):
        assert heading in table
    assert "Drop flume" not in table and "The cost of each effect" not in table  # not asked for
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

def test_unknown_problem_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "study"
    done = run_module("tmps.tools.study", "--problems", "tank", "--out", out, timeout=120)
    assert done.returncode == 2
    assert "--problems" in done.stderr and "still_tank" in done.stderr
    assert not out.exists()
