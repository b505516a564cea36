"""Wall pressure extrapolated from the water (tmps/effects/wall_pressure.py).

The extrapolation P_f + rho0 g . (r_w - r_f) is exact, pair by pair, for a pressure field with the
hydrostatic gradient rho0 g, so every wall particle with water within r_e takes that field's value
at its own position, whatever its neighbourhood; one with none takes 0. In the still tank it
removes most of the alternation of the first water layers next to the floor."""
import numpy as np
import pytest

from tmps.kinds import Kind
from tmps.runner import run_scene
from tmps.scene import load_scene

from conftest import SCENES
from helpers import solver_with_field

RHO, G, G_X, H = 1000.0, 9.81, 2.0, 0.1


def hydrostatic(x):
    """P with grad P = rho (g_x, -g), zero at the surface's left end."""
    return RHO * (G_X * x[:, 0] + G * (H - x[:, 1]))


def test_walls_take_the_hydrostatic_pressure_of_the_water_around_them():
    scene = load_scene(SCENES / "hydrostatic.py", ["l0=0.01", "depth=0.1", "width=0.1", "wall_height=0.15",
                                                   f"g_x={G_X}", "extrapolated_wall_pressure=true"])
    solver, x = solver_with_field(scene, "p", hydrostatic)
    data = solver.particles.to_numpy()
    n = len(x)
    data["p"][:n][data["kind"][:n] != int(Kind.FLUID)] = 1e6  # the walls' and dummies' own values must not count
    solver.particles.from_numpy(data)
    solver.runtime("extrapolated_wall_pressure").after_pressure()
    data = solver.particles.to_numpy()
    kind, p = data["kind"][:n], data["p"][:n].astype(np.float64)
    wall, water = kind == int(Kind.WALL), kind == int(Kind.FLUID)
    distance = np.linalg.norm(x[wall][:, None, :] - x[water][None, :, :], axis=2)
    wetted = np.any((distance > 0) & (distance < solver.physics.re), axis=1)
    assert wetted.sum() > 20 and (~wetted).sum() >= 4  # the floor and wall faces; the walls above the water
    expected = np.maximum(hydrostatic(x[wall]), 0.0)
    np.testing.assert_allclose(p[wall][wetted], expected[wetted], atol=1e-4 * RHO * G * H)
    assert np.all(p[wall][~wetted] == 0.0)
    assert np.all(p[water] == pytest.approx(hydrostatic(x[water]), abs=1e-4 * RHO * G * H))  # the water's own: untouched


def test_the_still_tanks_first_layers_keep_to_the_hydrostatic_pressure(tmp_path):
    """l0 = 5 mm, the study's still tank: with the walls' own pressure (9) the first four layers
    above the floor alternate by up to 16% of rho g H; with the extrapolated wall pressure by 4%."""
    scene = load_scene(SCENES / "hydrostatic.py", ["l0=0.005", "depth=0.1", "width=0.1", "wall_height=0.15",
                                                   "t_end=0.5", "extrapolated_wall_pressure=true"])
    summary = run_scene(scene, tmp_path, video=False)
    assert summary["status"] == "finished"
    table = np.genfromtxt(tmp_path / "pressure.csv", delimiter=",", names=True)
    error = (table["p_measured_Pa"] - table["p_exact_Pa"]) / (RHO * G * H)
    assert np.abs(error[:4]).max() < 0.08, np.round(error[:6], 3)
    assert abs(summary["probes"]["bed_pressure_rel_error"]) < 0.015
