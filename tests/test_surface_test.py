"""The second free-surface test (tmps/effects/surface_test.py) on a uniformly stretched lattice block:
every particle has n < n0, so (9) alone gives P = 0 everywhere; with the centroid test the
particles whose neighbourhood is complete take (9) without the cut at zero, the outer rows keep 0."""
import numpy as np
import pytest

from tmps.effects import CentroidSurfaceTest, Gravity
from tmps.errors import InputError

from helpers import lattice_block_scene, solver_with_field

L0, SIZE, STRETCH = 0.01, 0.2, 1.02


def stretched_pressures(effects):
    solver, x = solver_with_field(lattice_block_scene(l0=L0, size=SIZE, effects=effects), "x", lambda x: STRETCH * x)
    solver._rebuild()  # the lists at the stretched positions (the build may sort the particles again)
    solver._density_and_pressure(solver.grid.lists)
    for rt in solver.runtimes_with("after_pressure"):
        rt.after_pressure()
    data = solver.particles.to_numpy()
    n = len(x)
    return solver, data["x"][:n].astype(np.float64), data["n"][:n].astype(np.float64), data["p"][:n].astype(np.float64)


def test_inside_the_water_a_low_number_density_gives_negative_pressure():
    plain = stretched_pressures((Gravity(),))
    assert np.all(plain[2] < plain[0].physics.n0) and np.all(plain[3] == 0.0)  # (9) cuts every particle to 0
    solver, x, n, p = stretched_pressures((Gravity(), CentroidSurfaceTest()))
    ph = solver.physics
    size = STRETCH * SIZE
    edge = np.minimum(x, size - x).min(axis=1)  # distance to the block's nearest side
    inside = edge > ph.re  # the neighbourhood complete
    outer = edge < STRETCH * L0  # the outer row: the free surface
    assert inside.sum() > 200 and outer.sum() > 60
    np.testing.assert_allclose(p[inside], ph.c**2 * ph.rho * (n[inside] / ph.n0 - 1.0), rtol=1e-5)
    assert np.all(p[inside] < 0.0)
    assert np.all(p[outer] == 0.0)
    assert solver.runtime("surface_test").figures()["surface_test_interior_particle_steps"] >= inside.sum()


def test_bad_shift_names_itself():
    from tmps.scene import SceneParams

    with pytest.raises(InputError, match="surface_shift"):
        SceneParams(surface_shift=1.5)
