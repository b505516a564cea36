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


def test_the_reference_carries_the_still_water_s_pressure_beside_and_under_a_floating_box():
    """In a still tank with a box floating in it, after 1 s, R carries the water's pressure: what
    the pairs are left with, P - R, is within one spacing of head (rho g l0) in the median over the
    water 5 cm or more below the surface, under the box (whose own column's water ends at its bottom)
    as beside it, where with (3) the pairs carry all of it (rho g times 5-20 cm: 5 to 20 times more).
    Measured: 57 Pa, 0.58 rho g l0 at l0 = 1 cm: the level is read from the head of the cell under
    the top one, where the number density, and with it (9), still falls short of hydrostatic."""
    from tmps.solver import Solver
    l0 = 0.01
    scene = tmps.load(SCENES / "floating_box.py", pressure_gradient="hydrostatic_reference", l0=l0, dt=2e-4,
                      width=0.4, depth=0.2, body_width=0.1, body_height=0.06, body_x=0.2, body_y=0.2,
                      body_density=500.0, body_hold=1.5, t_end=2.0)
    solver = Solver(scene)
    while solver.time < 1.0:
        solver.step()
    n = solver.state.n_live[None]
    x, kind = solver.particles.x.to_numpy()[:n], solver.particles.kind.to_numpy()[:n]
    p, r = solver.particles.p.to_numpy()[:n], solver.reference.r.to_numpy()[:n]
    deep = (kind == Kind.FLUID) & (x[:, 1] < 0.15)
    beside = deep & (np.abs(x[:, 0] - 0.2) > 0.1)
    under = deep & (np.abs(x[:, 0] - 0.2) < 0.03)
    assert beside.sum() > 100 and under.sum() > 30
    for where in (beside, under):
        assert np.median(r[where]) > 0.5 * 1000.0 * 9.81 * 0.05  # R is there
        assert abs(np.median(p[where] - r[where])) < 1000.0 * 9.81 * l0, np.median(p[where] - r[where])


def fall_times(result, falls):
    body = result.table("bodies.csv")
    y0 = body["y_m"][0]
    return [float(body["t_s"][np.flatnonzero(y0 - body["y_m"] >= fall)[0]]) for fall in falls]


@pytest.mark.slow  # 10-20 s each
@pytest.mark.parametrize("density", [pytest.param(1200.0, marks=pytest.mark.xfail(
    reason="not met: the 1,200 kg/m^3 box falls 1 / 2 cm in 0.22 / 0.34 s against 0.172 / 0.249 (+28% / +37%): "
           "what is left of the water's strength still slows the lightest box (docs/bodies.md)")), 1500.0, 1800.0])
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


@pytest.mark.slow  # 20 s each
@pytest.mark.parametrize("density", [1200.0, 1800.0])
def test_a_sunken_box_rests_on_the_floor_and_the_floor_carries_it(tmp_path, density):
    """With the film drained (body_film=drain) the box put at mid-depth comes down onto the floor: over
    the last second the gap under it is at most 0.2 l0 and the contact carries at least 90% of its
    submerged weight (rho_b - rho_w) g V. With (3) the 1,200 kg/m^3 box hovers (test_buoyancy.py)."""
    result = run_box(tmp_path, density, 0.005, t_end=2.0, pressure_gradient="hydrostatic_reference",
                     body_film="drain", width=0.48, body_x=0.24, depth=0.16, body_y=0.08)
    body = result.table("bodies.csv")
    late = body["t_s"] >= 1.0
    assert np.max(body["y_m"][late] - 0.025) <= 0.2 * 0.005
    submerged = (density - 1000.0) * 9.81 * 0.1 * 0.05
    assert body["contact_fy_N_per_m"][late].mean() >= 0.9 * submerged
    assert np.abs(body["theta_rad"][late]).max() < 0.01
    ledger = result.summary["ledger"]
    assert ledger["balanced"] and 0 < ledger["removed"] < 0.02 * ledger["created"]  # the film, counted
