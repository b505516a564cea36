"""Rigid bodies in water (tmps/effects/bodies.py): momentum between water and body, rigidity, the
water inside a body removed, bad bodies refused, a heavy disc dropped into a tank, a body's momentum
against the impulse of its forces (the box in still water: tests/test_buoyancy.py)."""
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
