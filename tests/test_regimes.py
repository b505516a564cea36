"""The regime map command (tmps.tools.regimes) end to end at a coarse spacing: a rising branch of
two levels in one run and an independent run, collected into regime_map.csv, .md and .png."""
import csv

import pytest

from conftest import SCENES, run_module

pytestmark = pytest.mark.slow  # the regime map's own runs


def test_a_rising_branch_and_an_independent_run_make_the_map(tmp_path):
    done = run_module("tmps.tools.regimes", SCENES / "undular.py", "--levels", "0.11,0.13", "--observe", "1",
                      "--branches", "rising", "--independent", "0.12", "--pools", "0.15", "--set", "l0=0.02",
                      "--set", "dt=4e-4", "--jobs", "2", "--out", tmp_path, timeout=900)
    assert done.returncode == 0, done.stderr + done.stdout
    with open(tmp_path / "regime_map.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["branch"], r["target_m"]) for r in rows] == [("rising", "0.11"), ("rising", "0.13"),
                                                            ("pool 15 cm", "0.12")]
    for r in rows:
        assert abs(float(r["depth_m"]) - float(r["target_m"])) < 0.01  # each level held near its target
        assert int(r["windows"]) == 1 and r["verdict"]
        assert abs(sum(float(r[k]) for k in r if k.startswith("fraction_")) - 1.0) < 1e-6
    assert float(rows[1]["t_start_s"]) > float(rows[0]["observed_from_s"])  # the second level follows the first
    assert (tmp_path / "regime_map.png").stat().st_size > 20_000 and (tmp_path / "regime_map.md").exists()
    assert (tmp_path / "points" / "rising" / "levels.csv").exists()


def test_bad_levels_are_refused_before_anything_runs(tmp_path):
    done = run_module("tmps.tools.regimes", SCENES / "undular.py", "--levels", "0.11,0.5", "--out", tmp_path / "out")
    assert done.returncode == 2 and "h_out_levels = 0.5" in done.stderr
    assert not (tmp_path / "out").exists()
