"""The pressure gradient about a local hydrostatic reference (tmps/effects/hydrostatic_reference.py):
the reference is the hydrostatic pressure of the water standing over each point, and with it a box
heavier than the water sinks at the rate drag allows, from any depth (docs/bodies.md, "Remedies
measured")."""
import numpy as np
import pytest

import tmps
from conftest import SCENES
from test_buoyancy import run_box, time_to_sink
from tmps.errors import InputError
from tmps.kinds import Kind


@pytest.mark.parametrize("name, value", [("background_pressure", -1.0), ("reference_level_time", 0.0),
                                         ("pressure_gradient", "hydrostatic")])
def test_the_reference_s_parameters_are_checked(name, value):
    with pytest.raises(InputError, match=name):
        tmps.load(SCENES / "hydrostatic.py", **{name: value})


def test_the_reference_is_the_hydrostatic_pressure_of_the_water_over_each_point():
    """In a still tank with a box floating in it, R = rho g (H - y) everywhere below the surface H:
    under the box (whose own column's water ends at its bottom) as beside it."""
    from tmps.solver import Solver
    scene = tmps.load(SCENES / "floating_box.py", pressure_gradient="hydrostatic_reference", l0=0.01, width=0.4,
                      depth=0.2, body_width=0.1, body_height=0.06, body_x=0.2, body_y=0.2, body_density=500.0)
    solver = Solver(scene)
    reference = solver.reference
    reference.before_predict()
    reference.after_pressure()
    n = solver.state.n_live[None]
    x, kind = solver.particles.x.to_numpy()[:n], solver.particles.kind.to_numpy()[:n]
    r = reference.r.to_numpy()[:n]
    water = kind == Kind.FLUID
    level = x[water, 1].max() + 0.5 * 0.01  # the top row of particles stands for the half spacing over it
    exact = 1000.0 * 9.81 * (level - x[water, 1])
    assert np.max(np.abs(r[water] - exact)) < 1e-3 * exact.max()
    under = water & (np.abs(x[:, 0] - 0.2) < 0.03) & (x[:, 1] < 0.17)
    assert under.sum() > 50
    assert np.max(np.abs(r[under] - 1000.0 * 9.81 * (level - x[under, 1]))) < 1e-3 * exact.max()


def fall_times(result, falls):
    body = result.table("bodies.csv")
    y0 = body["y_m"][0]
    return [float(body["t_s"][np.flatnonzero(y0 - body["y_m"] >= fall)[0]]) for fall in falls]


@pytest.mark.slow  # 10-20 s each
@pytest.mark.parametrize("density", [1200.0, 1500.0, 1800.0])
def test_a_heavy_box_sinks_in_the_time_drag_and_added_mass_give(tmp_path, density):
    """A 10 x 5 cm box at rest at mid-depth of 16 cm in a tank 0.48 m wide falls 1 and 2 cm within 30%
    of the time of drag and added mass (time_to_sink: C_d = 2.5 broadside, Delany & Sorensen 1953, on
    the gaps' speed; a flat plate's added mass, Newman 1977). With (3) alone the 1,200 kg/m^3 box
    moves 5 mm and stops."""
    result = run_box(tmp_path, density, 0.005, t_end=0.45, pressure_gradient="hydrostatic_reference", width=0.48,
                     body_x=0.24, depth=0.16, body_y=0.08)
    assert result.status == "finished"
    for fall, t in zip((0.01, 0.02), fall_times(result, (0.01, 0.02))):
        expected = time_to_sink(density, fall, tank=0.48)
        assert abs(t - expected) < 0.3 * expected, (fall, t, expected)


@pytest.mark.slow  # 40 s
def test_a_heavy_box_sinks_as_fast_from_20_cm_as_from_8_cm(tmp_path):
    """No strength that grows with depth: the 1,500 kg/m^3 box falls its first 3 cm in the same time
    (within 20%) with its bottom 20 cm below the surface as 5.5 cm below it. With (3) alone it moves
    8 mm from 20 cm and stops."""
    shallow = run_box(tmp_path / "shallow", 1500.0, 0.005, t_end=0.3, pressure_gradient="hydrostatic_reference",
                      width=0.48, body_x=0.24, depth=0.16, body_y=0.08)
    deep = run_box(tmp_path / "deep", 1500.0, 0.005, t_end=0.3, pressure_gradient="hydrostatic_reference",
                   width=0.48, body_x=0.24, depth=0.3, body_y=0.225, wall_height=0.4)
    for a, b in zip(fall_times(shallow, (0.01, 0.02, 0.03)), fall_times(deep, (0.01, 0.02, 0.03))):
        assert abs(a - b) < 0.2 * a, (a, b)
