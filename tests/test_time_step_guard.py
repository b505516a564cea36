"""The time-step guard computes its limits on the device: the same dt, step by step, as the host's
formulas (tmps.effects.time_step_guard.limits) from the step's largest speed and acceleration; the
time the host accumulates from the device's log is the sum of those steps; ``stop`` ends a run
whose dt breaks a limit before it takes a step."""
import json
import math

import numpy as np
import pytest

from tmps.effects.time_step_guard import limits
from tmps.kinds import Kind
from tmps.scene import load_scene
from tmps.solver import Solver

from conftest import SCENES, run_cli


def test_device_dt_follows_the_host_formulas_step_by_step():
    # particles that start 0.4 l0 apart store elastic energy: large accelerations make dt adapt
    # and a dt at the acoustic limit (c dt / l0 = 0.3) leaves no room
    scene = load_scene(SCENES / "hydrostatic.py", ["l0=0.01", "close_pairs=4", "dt=2e-4", "time_step_guard=adapt"])
    ph = scene.physics
    solver = Solver(scene)
    first = min(ph.dt, min(limits(ph, 0.0, math.hypot(ph.g, ph.g_x)).values()))
    assert solver.dt == pytest.approx(first, rel=1e-6)
    gravity = np.array([ph.g_x, -ph.g])
    used, adapted = [], 0
    for _ in range(300):
        used.append(solver.dt)
        solver.step()
        snap = solver.state.snapshot(vacant=True)  # slot order, as acc
        fluid = snap["kind"] == Kind.FLUID
        speed = float(np.linalg.norm(snap["v"][fluid].astype(np.float64), axis=1).max())
        acc = solver.acc.to_numpy()[: len(fluid)][fluid].astype(np.float64)
        acceleration = float(np.linalg.norm(acc - gravity, axis=1).max())
        expected = min(ph.dt, min(limits(ph, speed, acceleration).values()))
        assert solver.dt == pytest.approx(expected, rel=1e-5)
        adapted += expected < ph.dt
    assert adapted >= 5  # the test saw the guard at work
    assert solver.guard.figures()["adapted_steps"] == adapted
    assert solver.guard.figures()["dt_min_used_s"] == pytest.approx(min(used[1:] + [solver.dt]), rel=1e-6)
    assert solver.time == pytest.approx(sum(used), rel=1e-6)


def test_stop_mode_ends_a_run_whose_dt_breaks_the_acoustic_limit(tmp_path):
    # c dt / l0 = 15 * 0.004 / 0.02 = 3, ten times the acoustic limit
    done = run_cli(SCENES / "hydrostatic.py", "--set", "l0=0.02", "--set", "dt=0.004", "--set", "time_step_guard=stop",
                   "--no-video", "--out", tmp_path)
    assert done.returncode == 3, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"].startswith("stopped: time step: dt = 0.004 s breaks the acoustic limit")
    assert summary["steps"] == 0 and summary["stop_details"]["limit"] == "acoustic"


def test_adapting_run_ends_at_t_end(tmp_path):
    done = run_cli(SCENES / "block_drop.py", "--set", "l0=0.02", "--t-end", "0.05", "--no-video", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["time_step_guard"] == "adapt"
    assert summary["simulated_time_s"] == pytest.approx(0.05, abs=summary["params"]["dt"])
