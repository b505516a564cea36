"""Still tank: bed pressure and the pressure profile against rho g (H - z); the gauge and the point
probe; no particle leaves the tank."""
import csv

import numpy as np
import pytest

from tmps.kinds import Kind
from tmps.runner import run_scene
from tmps.scene import load_scene

from conftest import SCENES


@pytest.fixture(scope="module")
def still_tank(tmp_path_factory):
    out = tmp_path_factory.mktemp("hydrostatic")
    scene = load_scene(SCENES / "hydrostatic.py", ["l0=0.01", "depth=0.2", "t_end=1.0"])
    summary = run_scene(scene, out, video=False)
    return scene, summary, out


def test_bed_pressure_within_5_percent_of_rho_g_h(still_tank):
    scene, summary, _ = still_tank
    probe = summary["probes"]
    p = scene.params
    assert probe["bed_pressure_exact_Pa"] == pytest.approx(p.rho * p.g * p.depth)
    assert probe["pressure_samples"] >= 50  # averaged over the second half of the run
    assert abs(probe["bed_pressure_rel_error"]) < 0.05


def test_pressure_profile_is_linear_in_depth(still_tank):
    """Linear over the depth, at the scale of two layers. Next to the fixed wall particles the tank
    may settle into a layered state in which the first layers above the bed alternate by up to
    15% of rho g H (a wavelength of 2 l0); whether it does at l0 = 10 mm depends on round-off
    alone: on the step that re-binned every step the single-layer R^2 was 0.997, and 0.965 with its neighbour sums taken
    in reverse order (rows and cells; see tests/record_step_reference.py), 0.979 with the neighbour
    lists. Averaging pairs of layers removes the alternation, not the hydrostatic trend (R^2 of the
    pairs: 0.9995, 0.9992, 0.9987)."""
    scene, summary, out = still_tank
    probe = summary["probes"]
    assert probe["profile_slope_Pa_per_m"] == pytest.approx(-scene.params.rho * scene.params.g, rel=0.05)
    table = np.genfromtxt(out / "pressure.csv", delimiter=",", names=True)
    assert len(table) == round(scene.params.depth / scene.params.l0)
    z, p = table["z_m"].reshape(-1, 2).mean(axis=1), table["p_measured_Pa"].reshape(-1, 2).mean(axis=1)
    fit = np.polyfit(z, p, 1)
    r2 = 1.0 - ((p - np.polyval(fit, z)) ** 2).sum() / ((p - p.mean()) ** 2).sum()
    assert r2 > 0.99
    rho_g_h = scene.params.rho * scene.params.g * scene.params.depth
    assert np.abs(table["p_measured_Pa"] - table["p_exact_Pa"]).max() < 0.2 * rho_g_h  # the layering's bound


def test_the_gauge_reads_the_depth_and_the_point_probe_the_hydrostatic_pressure(still_tank):
    """The point probe at mid-depth read 890 Pa (rho g H / 2 = 981 Pa; the tank's layer means at
    z = 9.5 and 10.5 cm read 970 and 884 Pa): held to the layer profile within 10% and to the exact
    value within 15%. The water there stays still: its largest |u| and |v| over the second half were
    0.040-0.058 m/s under four summation orders of the same step (the lists summed forwards and
    backwards, each list's dummies among its other neighbours or after them), so a change of
    summation order alone moves them by 0.018 m/s; held below 5% of sqrt(g H) = 0.070 m/s."""
    scene, summary, out = still_tank
    p = scene.params
    probe = summary["probes"]
    assert probe["gauges_x_m"] == [0.5 * p.width]
    assert abs(probe["gauge_mean_level_second_half_m"][0] - p.depth) <= 0.5 * p.l0
    with open(out / "point_probes.csv") as f:
        rows = list(csv.DictReader(f))
    table = {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}
    late = table["t_s"] >= 0.5 * p.t_end
    name = f"x{0.5 * p.width:g}_y{0.5 * p.depth:g}m"
    measured = np.mean(table[f"p_{name}_Pa"][late])
    assert measured == pytest.approx(p.rho * p.g * 0.5 * p.depth, rel=0.15)
    layers = np.genfromtxt(out / "pressure.csv", delimiter=",", names=True)
    assert measured == pytest.approx(np.interp(0.5 * p.depth, layers["z_m"], layers["p_measured_Pa"]), rel=0.1)
    still = 0.05 * np.sqrt(p.g * p.depth)
    assert np.abs(table[f"u_{name}_m_per_s"][late]).max() < still and np.abs(table[f"v_{name}_m_per_s"][late]).max() < still
    assert (out / "gauges.csv").read_text().splitlines()[0] == f"t_s,level_x{0.5 * p.width:g}m_m"
    assert (out / "gauges.png").stat().st_size > 5_000


def test_no_particle_leaves_the_tank(still_tank):
    scene, summary, _ = still_tank
    assert summary["status"] == "finished"
    assert summary["particles_final"] == summary["particles_initial"]
    assert summary["particles_final"]["left_domain"] == 0
    # the water stays still: no particle faster than a small fraction of sqrt(g H)
    assert summary["max_speed_m_per_s"] < 0.25 * np.sqrt(scene.params.g * scene.params.depth)


def test_fluid_stays_inside_the_walls():
    from tmps.solver import Solver

    scene = load_scene(SCENES / "hydrostatic.py", ["l0=0.01", "t_end=0.2"])
    solver = Solver(scene)
    for _ in range(2000):
        solver.step()
    snap = solver.state.snapshot()
    fluid = snap["x"][snap["kind"] == Kind.FLUID]
    assert len(fluid) == scene.particles.count(Kind.FLUID)
    assert np.all(np.isfinite(fluid))
    assert fluid[:, 0].min() > 0.0 and fluid[:, 0].max() < scene.params.width
    assert fluid[:, 1].min() > 0.0
