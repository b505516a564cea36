"""Sweeps (tmps.tools.sweep): a grid run locally with one failing point, a rerun that skips the
points already done, and the same points on a Dask cluster the test starts on loopback."""
import csv
import json

import pytest

from conftest import SCENES, run_module

BASE = ["--set", "l0=0.02", "--set", "t_end=0.02"]


def rows_of(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.slow  # four runs of the sweep
def test_a_local_sweep_reports_its_failing_point_and_a_rerun_skips_the_done_ones(tmp_path):
    args = [SCENES / "hydrostatic.py", "--grid", "depth=0.1,0.15,-1", *BASE, "--jobs", "2", "--out", tmp_path,
            "--plot", "bed_pressure_Pa"]
    first = run_module("tmps.tools.sweep", *args)
    assert first.returncode == 1, first.stderr  # one point failed
    rows = rows_of(tmp_path / "sweep.csv")
    assert [r["depth"] for r in rows] == ["0.1", "0.15", "-1"]
    assert [r["status"] for r in rows] == ["finished", "finished", "failed"]
    assert "depth = -1.0" in rows[2]["error"] and rows[0]["where"] == "local"
    assert float(rows[1]["bed_pressure_exact_Pa"]) > float(rows[0]["bed_pressure_exact_Pa"])
    assert (tmp_path / "sweep.md").exists() and (tmp_path / "sweep.png").stat().st_size > 5_000
    again = run_module("tmps.tools.sweep", *args)
    assert "2 done before, 1 to run" in again.stdout
    assert [r["wall_time_s"] for r in rows_of(tmp_path / "sweep.csv")][:2] == [r["wall_time_s"] for r in rows[:2]]


def test_the_same_sweep_runs_on_a_dask_cluster(tmp_path):
    from dask.distributed import LocalCluster

    from tmps.tools.sweep import sweep

    with LocalCluster(n_workers=1, threads_per_worker=2, host="127.0.0.1", dashboard_address=None,
                      processes=True) as cluster:
        rows = sweep(SCENES / "hydrostatic.py", {"depth": ["0.1", "0.15"]}, sets=["l0=0.02", "t_end=0.02"],
                     scheduler=cluster.scheduler_address, out=tmp_path, log=lambda *a: None)
    assert [r["status"] for r in rows] == ["finished", "finished"]
    assert all(r["where"].startswith("tcp://127.0.0.1:") for r in rows), [r["where"] for r in rows]
    assert (tmp_path / "points" / "depth-0.15" / "summary.json").exists()


def test_a_point_in_double_precision_and_a_rerun_of_done_points(tmp_path):
    from tmps.tools.sweep import command, sweep

    cmd = command(SCENES / "hydrostatic.py", {"l0": "0.02", "fp64": "true"}, ["t_end=0.01"], tmp_path, False, "cpu")
    assert "--fp64" in cmd and "fp64=true" not in cmd and cmd[cmd.index("l0=0.02") - 1] == "--set"
    assert "--fp64" not in command(SCENES / "hydrostatic.py", {"fp64": "false"}, [], tmp_path, False, "cpu")
    done = tmp_path / "points" / "p"
    done.mkdir(parents=True)
    (done / "summary.json").write_text('{"status": "finished", "stale": true}\n')
    rows = sweep(SCENES / "hydrostatic.py", points={"p": {"l0": "0.02", "fp64": "true"}}, sets=["t_end=0.01"],
                 jobs=1, out=tmp_path, rerun=True, log=lambda line: None)
    summary = json.loads((done / "summary.json").read_text())
    assert rows[0]["status"] == "finished" and "stale" not in summary and summary["precision"] == "f64"
    assert json.loads((done / "point.json").read_text())["process_s"] > 0
