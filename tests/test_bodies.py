"""Rigid bodies in water (tmps/effects/bodies.py): momentum between water and body, rigidity,
buoyancy at two spacings, sinking and resting, the water inside a body removed, bad bodies refused."""
import numpy as np
import pytest

import tmps
from conftest import SCENES
from tmps.effects.bodies import RigidBodies
from tmps.errors import InputError
from tmps.geometry import Box, lattice_particles
from tmps.kinds import Kind
from tmps.scene import Physics, Scene, SceneParams
from tmps.shapes import Body
from tmps.solver import Solver


def free_blob_with_a_body(l0=0.01, body_speed=0.5, fp64=False):
    """A square of water in no gravity and no walls with a box inside it thrown sideways: only water
    and body act on each other."""
    p = SceneParams(l0=l0, g=0.0, viscosity=True, nu=1e-3, dt=1e-4)
    water = Box(0.0, 0.0, 0.3, 0.3)
    particles = lattice_particles(l0, p.re_over_l0, water, [water], [])
    physics = Physics.from_params(p, u_max=1.0)
    body = Body("rectangle", 700.0, 0.15, 0.15, width=0.06, height=0.04, u=body_speed, omega=2.0)
    particles, record, removed = RigidBodies.from_params(p, [body]).place(particles)
    scene = Scene(name="blob", params=p, physics=physics, effects=p.effects(record), particles=particles,
                  domain=water.grown(0.2), view=water, fluid_removed_at_start=removed)
    return scene, record


def momentum(solver, runtime, record):
    snap = solver.state.snapshot()
    fluid = snap["kind"] == Kind.FLUID
    m = solver.physics.rho * solver.physics.l0 ** 2
    mass, _ = record.mass_and_inertia(record.bodies[0])
    return m * snap["v"][fluid].astype(np.float64).sum(0) + mass * runtime.state()["v"][0].astype(np.float64)


@pytest.mark.slow  # the bodies' kernels compile: a minute on two cores
def test_water_and_body_exchange_momentum_and_the_body_keeps_its_shape():
    scene, record = free_blob_with_a_body()
    assert scene.fluid_removed_at_start == 24  # 6 x 4 nodes of 1 cm
    solver = Solver(scene)
    runtime = solver.runtime("bodies")
    p0 = momentum(solver, runtime, record)
    mass, _ = record.mass_and_inertia(record.bodies[0])
    ids = np.arange(record.first_id, record.first_id + runtime.n_particles)

    def body_positions():
        s = solver.state.snapshot()
        order = np.argsort(s["id"])
        return s["x"][order][np.isin(s["id"][order], ids)].astype(np.float64)

    start = body_positions()
    for _ in range(300):
        solver.step()
    p1 = momentum(solver, runtime, record)
    v_body = runtime.state()["v"][0]
    assert v_body[0] < 0.45  # the water has braked it
    lost = mass * (0.5 - v_body[0])
    assert lost > 0.05 * mass * 0.5
    # what the body lost, the water gained: the total is kept to round-off (f32 sums over ~900 particles)
    assert np.abs(p1 - p0).max() < 2e-3 * lost, (p0, p1, lost)
    end = body_positions()
    d0 = np.linalg.norm(start[:, None] - start[None], axis=-1)
    d1 = np.linalg.norm(end[:, None] - end[None], axis=-1)
    assert np.abs(d1 - d0).max() < 1e-5  # rigid: every distance kept (f32 positions of ~0.2 m)
    assert runtime.state()["theta"][0] != 0.0


def run_box(tmp_path, density, l0, t_end=1.2, **sets):
    """A 10 x 5 cm box in a tank 0.24 m wide, 0.12 m deep, started with its centre at the surface."""
    dt = 1e-4 * l0 / 0.005  # c dt / l0 as at 5 mm
    values = dict(l0=l0, dt=dt, t_end=t_end, body_density=density, width=0.24, depth=0.12, body_width=0.1,
                  body_height=0.05, body_x=0.12, body_y=0.12)
    values.update(sets)
    return tmps.run(SCENES / "floating_box.py", out=tmp_path, **values)


def late_means(result, t_from):
    """The body's mean centre height and the water level (the tank's two gauges) after t_from."""
    body, gauges = result.table("bodies.csv"), result.table("gauges.csv")
    late, glate = body["t_s"] >= t_from, gauges["t_s"] >= t_from
    levels = [np.nanmean(gauges[name][glate]) for name in gauges.dtype.names if name.startswith("level")]
    return body, late, float(body["y_m"][late].mean()), float(np.mean(levels))


def draft_of(tmp_path, density, l0):
    result = run_box(tmp_path, density, l0)
    assert result.status == "finished"
    body, late, y, level = late_means(result, 0.8)
    assert body["y_m"][late].std() < 0.1 * l0  # at rest
    assert result.summary["bodies_largest_overlap_over_l0"] == 0.0  # it never touched the floor or walls
    return level - (y - 0.025)


@pytest.mark.slow  # 15-20 s each
@pytest.mark.parametrize("density", [500.0, 800.0])
def test_a_box_floats_at_its_draft(tmp_path, density):
    """Draft rho_b / rho_w of the height, to within 5%, measured against the water level of the
    tank's gauges: at l0 = 5 mm 1.036 (500 kg/m^3) and 0.980 (800) of it."""
    draft = draft_of(tmp_path, density, 0.005)
    assert draft == pytest.approx(density / 1000.0 * 0.05, rel=0.05)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the box hovers: after its plunge a 1,200 kg/m^3 box sinks at about 1 cm/s with "
                   "the water's force at 1.01-1.02 of its weight (l0 = 5 and 2.5 mm alike): the water at rest, its "
                   "particles ordered, holds 100-250 Pa at 8 cm depth like a weak solid; see docs/bodies.md")
def test_a_box_heavier_than_water_sinks_and_rests_on_the_floor(tmp_path):
    result = run_box(tmp_path, 1200.0, 0.005, t_end=0.8)
    body, late, y, _ = late_means(result, 0.6)
    assert y - 0.025 == pytest.approx(0.0, abs=0.01 * 0.005)  # on the floor, within the allowed overlap
    assert np.abs(body["v_m_per_s"][late]).max() < 1e-3 and np.abs(body["u_m_per_s"][late]).max() < 1e-3
    assert np.abs(body["theta_rad"][late]).max() < 0.01
    # the floor carries the weight less the buoyancy: (1200 - 1000) g V
    carried = body["contact_fy_N_per_m"][late].mean()
    assert carried == pytest.approx(200.0 * 9.81 * 0.1 * 0.05, rel=0.1)
    assert result.summary["bodies_largest_overlap_over_l0"] < 0.01


def time_to_sink(density, fall, width=0.1, height=0.05, tank=0.24, drag=2.5, rho=1000.0, g=9.81):
    """The time a box W x H broadside (per unit width) takes to sink ``fall`` from rest in a tank B wide:
    (rho_b V + m_a) dU/dt = (rho_b - rho) g V - rho C_d W U_g^2 / 2, with the added mass of a flat plate
    broadside, m_a = rho pi (W/2)^2 (Newman 1977, Marine Hydrodynamics, sec. 4.13), the drag coefficient
    of a 2:1 rectangle broadside at Re ~ 1e4, C_d = 2.5 (Delany & Sorensen 1953, NACA TN 3038), on the
    speed through the tank's gaps beside it, U_g = U B / (B - W) (continuity: the water it displaces
    rises past it)."""
    mass = density * width * height + rho * np.pi * (width / 2) ** 2
    weight = (density - rho) * g * width * height
    u, y, t, h = 0.0, 0.0, 0.0, 1e-4
    while y < fall:
        gap = u * tank / (tank - width)
        u += h * (weight - 0.5 * rho * drag * width * gap * gap) / mass
        y += h * u
        t += h
    return t


@pytest.mark.slow  # a minute and a half
def test_with_its_surface_pressure_a_heavy_box_sinks_as_drag_and_added_mass_allow(tmp_path):
    """``body_pressure=surface`` (tmps/effects/bodies.py): the box's pressure force is the water's
    pressure on its surface, not the reactions of (3)'s pairs, which also carry the lattice's shear.
    A 1,500 kg/m^3 box at rest at mid-depth of 16 cm reaches the floor's film (bottom 1 l0 above the
    floor: a layer of particles stays under it) 0.33 s after its start, against 0.30 s by
    time_to_sink to the same height; with the pairs (the default) it had sunk 3 cm in 0.6 s."""
    result = run_box(tmp_path, 1500.0, 0.005, t_end=0.45, depth=0.16, body_y=0.08, body_pressure="surface")
    body = result.table("bodies.csv")
    near = np.flatnonzero(body["y_m"] - 0.025 <= 0.005)
    assert len(near), body["y_m"].min()
    expected = time_to_sink(1500.0, 0.08 - 0.025 - 0.005)
    assert body["t_s"][near[0]] == pytest.approx(expected, rel=0.3)


@pytest.mark.slow  # 30 s
def test_a_body_as_dense_as_water_stays_where_it_was_put(tmp_path):
    result = run_box(tmp_path, 1000.0, 0.005, t_end=0.6, body_y=0.06)
    body, _, _, _ = late_means(result, 0.0)
    drift = np.hypot(body["x_m"] - 0.12, body["y_m"] - 0.06).max()
    assert drift < 0.5 * 0.005, drift


def test_fluid_inside_a_body_is_removed_and_counted_and_bad_bodies_are_refused():
    scene = tmps.load(SCENES / "floating_box.py", l0=0.005, width=0.24, depth=0.12, body_width=0.1, body_height=0.05,
                      body_x=0.12, body_y=0.12)
    assert scene.fluid_removed_at_start == 20 * 5  # the box's lower half, 20 x 5 nodes of 5 mm
    for changes, name in ((dict(body_width=0.005), "width"), (dict(body_height=-0.05), "height"),
                          (dict(body_density=0.0), "density"), (dict(body_y=0.01), "overlaps a fixed solid"),
                          (dict(body_width=0.0123), "whole number"), (dict(body_shape="cube"), "shape")):
        with pytest.raises(InputError, match=name):
            tmps.load(SCENES / "floating_box.py", l0=0.005, **changes)
    p = SceneParams(l0=0.01)
    water = Box(0.0, 0.0, 0.3, 0.3)
    particles = lattice_particles(0.01, p.re_over_l0, water, [water], [])
    boxes = [Body("rectangle", 500.0, 0.1, 0.1, width=0.06, height=0.04),
             Body("disc", 500.0, 0.14, 0.1, radius=0.02)]
    with pytest.raises(InputError, match="overlaps body 0"):
        RigidBodies.from_params(p, boxes)
    touching = [boxes[0], Body("rectangle", 500.0, 0.16, 0.1, width=0.06, height=0.04)]  # edge to edge
    assert RigidBodies.from_params(p, touching).place(particles)[1].bodies == tuple(touching)


@pytest.mark.slow  # 20 s
def test_a_heavy_disc_dropped_into_a_tank_keeps_the_ledger_and_no_water_enters_it(tmp_path):
    l0 = 0.01
    result = tmps.run(tmps.load(SCENES / "floating_box.py", l0=l0, depth=0.12, width=0.3, wall_height=0.4,
                                body_shape="disc", body_radius=0.03, body_density=2300.0, body_x=0.15, body_y=0.25,
                                t_end=1.2), out=tmp_path)
    s = result.summary
    assert s["status"] == "finished" and s["ledger"]["balanced"], s["ledger"]
    rows = result.table("bodies.csv")
    end = rows[rows["t_s"] == rows["t_s"].max()][0]
    assert end["y_m"] < 0.03 + 0.01 * l0 + 1e-9 + 0.005  # it fell through the water to the floor (centre 3 cm up)
    assert s["bodies_largest_overlap_over_l0"] < 0.5 and s["max_speed_m_per_s"] < 5.0
    x = result.particles["x"][result.particles["kind"] == Kind.FLUID]
    inside = np.hypot(x[:, 0] - end["x_m"], x[:, 1] - end["y_m"]) < 0.03 - 0.25 * l0
    assert not inside.any()


@pytest.mark.slow  # 25 s
def test_a_body_s_momentum_follows_the_impulse_of_the_water_contact_and_weight():
    """A 2,300 kg/m^3 box dropped into a tank, through the water onto the floor: over 0.6 s its
    momentum changes by the impulse of the forces reported for it (water, contact, weight), step by
    step, within 1% of the largest momentum it had. It lands within l0 of the floor; whether it then
    touches it or rests on the layer of water under it (0.6 l0: docs/bodies.md) is drawn by
    round-off (it touched on an Intel Xeon, rested on the layer on an AMD EPYC), so both count."""
    scene = tmps.load(SCENES / "floating_box.py", l0=0.01, depth=0.12, width=0.3, wall_height=0.4,
                      body_width=0.06, body_height=0.04, body_density=2300.0, body_x=0.15, body_y=0.2, t_end=0.6)
    solver = Solver(scene)
    runtime = solver.runtime("bodies")
    mass, _ = runtime.record.mass_and_inertia(runtime.record.bodies[0])
    weight = mass * np.array(solver.g, float) if solver.gravity else np.zeros(2)
    start = runtime.state()["v"][0].astype(np.float64) * mass
    impulse, largest, lowest = np.zeros(2), 0.0, np.inf
    while solver.time < 0.6 - 1e-9:
        dt = solver.dt
        solver.step()
        s = runtime.state()
        impulse += dt * (s["f_fluid"][0] + s["f_contact"][0] + weight)
        largest = max(largest, float(np.hypot(*s["v"][0])) * mass)
        lowest = min(lowest, float(s["x"][0][1]) - 0.02)  # the box's bottom above the floor
    change = runtime.state()["v"][0].astype(np.float64) * mass - start
    assert lowest < 0.01 and largest > 0.1  # it fell through the water to the floor (within l0)
    assert np.abs(change - impulse).max() < 0.01 * largest, (change, impulse)
