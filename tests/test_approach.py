"""The approach flow: the inlet's velocity profiles, each row entering on its own, the profile
measured at the inlet. (The tailwater's hold through the observation: tests/test_flume.py.)"""
import json
import math

import numpy as np
import pytest

from tmps.effects import Inflow
from tmps.effects.inflow import KARMAN
from tmps.kinds import Kind
from tmps.scene import load_scene
from tmps.solver import Solver

from conftest import SCENES, run_cli


def inlet(profile, **kw):
    return Inflow(x_end=-0.3, bed=0.1, depth=0.05, velocity=0.8, l0=0.005, profile=profile, **kw)


def test_the_uniform_profile_is_a_plug():
    assert np.array_equal(inlet("uniform").row_velocities, np.full(10, 0.8))


def test_the_power_law_has_its_exponent_and_the_inlets_discharge():
    record = inlet("power", exponent=1 / 7)
    u, y = record.row_velocities, record.row_heights
    assert u.mean() == pytest.approx(0.8, rel=1e-12)  # the same discharge as the plug
    assert record.rows * record.l0 * u.mean() == pytest.approx(record.discharge, rel=1e-12)
    np.testing.assert_allclose(u[1:] / u[0], (y[1:] / y[0]) ** (1 / 7), rtol=1e-12)
    # the continuous law's depth-mean is 7/8 of its surface value: the rows' mean lies close to it
    assert u[-1] == pytest.approx(0.8 * 8 / 7, rel=0.02)


def test_the_log_law_has_the_friction_velocity_of_its_discharge():
    record = inlet("log", roughness=0.001)
    u, y = record.row_velocities, record.row_heights
    u_star = record.friction_velocity
    # u = (u*/kappa) ln(30 y / k_s), whose depth-mean over the rows is the inlet's velocity
    np.testing.assert_allclose(u, u_star / KARMAN * np.log(30 * y / 0.001), rtol=1e-12)
    assert u.mean() == pytest.approx(0.8, rel=1e-12)
    # against the continuous law's depth mean, U = (u*/kappa)(ln(30 h / k_s) - 1): within 2%
    assert u_star == pytest.approx(KARMAN * 0.8 / (math.log(30 * 0.05 / 0.001) - 1), rel=0.02)


@pytest.mark.parametrize("profile", ["power", pytest.param("log", marks=pytest.mark.slow)])
def test_each_row_enters_each_time_it_has_moved_l0(profile):
    """Half a simulated second of the coarse flume: every row has appended floor(u_j t / l0)
    particles, so the volume delivered is l0^2 times their sum, q t to within a particle per row;
    each row's particles in the zone are l0 apart and move at its speed; the ledger balances."""
    scene = load_scene(SCENES / "plunging.py", ["l0=0.01", f"inflow_profile={profile}", "tailwater_set_by=controller"])
    solver = Solver(scene)
    inflow = scene.effect(Inflow)
    speeds = inflow.row_velocities
    assert len(set(np.round(speeds, 9))) == inflow.rows  # every row at its own speed
    heights = inflow.bed + inflow.row_heights
    for step in range(1, 5001):
        solver.step()
        if step % 1000 == 0:
            t, columns = solver.time, solver.runtime("inflow").columns
            np.testing.assert_array_equal(columns, np.floor(speeds * t / inflow.l0 + 1e-9).astype(int))
            volume = columns.sum() * inflow.l0**2
            assert abs(volume - inflow.discharge * t) <= inflow.rows * inflow.l0**2
            assert solver.ledger()["balanced"]
            # in the zone each row is a file of particles l0 apart at its own speed, the newest
            # between x_start + l0 / 2 and x_start + 3 l0 / 2
            snap = solver.state.snapshot()
            zone = snap["kind"] == Kind.INFLOW
            for j, (y, u) in enumerate(zip(heights, speeds)):
                mine = zone & (np.abs(snap["x"][:, 1] - y) < 1e-4)
                x = np.sort(snap["x"][mine, 0].astype(float))
                assert len(x) >= inflow.columns - 1, (j, x)
                np.testing.assert_allclose(np.diff(x), inflow.l0, atol=1e-5)
                assert inflow.x_start + 0.5 * inflow.l0 - 1e-5 <= x[0] < inflow.x_start + 1.5 * inflow.l0 + 1e-5
                np.testing.assert_allclose(snap["v"][mine, 0], u, rtol=1e-6)
    snap = solver.state.snapshot()
    assert np.isfinite(snap["x"]).all() and np.isfinite(snap["v"]).all()


@pytest.mark.slow  # three seconds of the coarse flume
def test_the_profile_measured_at_the_inlet_is_the_prescribed_one(tmp_path):
    """Three simulated seconds of the coarse flume with the 1/7 law: at the inlet section each
    row's mean u is within 5% of its prescribed velocity; the file and figure are written."""
    done = run_cli(SCENES / "plunging.py", "--set", "l0=0.01", "--set", "inflow_profile=power", "--set",
                   "tailwater_set_by=controller", "--t-end", "3",
                   "--no-video", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    probes = summary["probes"]
    assert probes["approach_profile"] == "power" and probes["approach_inlet_dry_rows"] == 0
    assert probes["approach_inlet_largest_departure"] <= 0.05
    rows = np.genfromtxt(tmp_path / "approach_profile.csv", delimiter=",", names=True)
    prescribed = rows["u_prescribed_m_per_s"][np.isfinite(rows["u_prescribed_m_per_s"])]
    np.testing.assert_allclose(rows["u_inlet_m_per_s"][:len(prescribed)], prescribed, rtol=0.05)
    low, high = probes["approach_thirds_u_m_per_s"]["step_edge"]
    assert high > low  # the faster water is still on top where the flow leaves the step
    assert (tmp_path / "approach_profile.png").stat().st_size > 10_000
    assert summary["ledger"]["balanced"] and summary["inflow_profile"] == "power"
