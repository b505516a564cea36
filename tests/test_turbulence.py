"""The sub-particle-scale turbulence model (tmps/effects/turbulence.py) on the perfect lattice, where
the gradient (3) and Laplacian (4) operators are exact for polynomials up to second degree.

For u = (Y^2, 0) with Y = y + Y0 > 0: G_xy = 2Y, |S| = 2Y, nu_t = 2 (C_s l0)^2 Y, and
div((nu + nu_t) grad u) = (nu + nu_t) * 2 + d(nu_t)/dy * 2Y = 2 nu + 8 (C_s l0)^2 Y:
the pair-averaged Laplacian reproduces both terms exactly away from the block's edges."""
import numpy as np
import pytest

from tmps.effects import Gravity, Turbulence, Viscosity
from tmps.errors import InputError

from helpers import lattice_block_scene, solver_with_field

L0, SIZE, Y0, C_S = 0.01, 0.2, 0.1, 0.5


def solver_with(velocity, effects):
    solver, x = solver_with_field(lattice_block_scene(l0=L0, size=SIZE, effects=effects), "v", velocity)
    reach = 2 * solver.physics.re + 1e-9  # the neighbours' own neighbourhoods are whole there
    inside = np.all((x > reach) & (x < SIZE - reach), axis=1)
    return solver, x, inside


def quadratic(x):
    return np.stack([(x[:, 1] + Y0) ** 2, np.zeros(len(x))], axis=1)


def test_eddy_viscosity_of_a_shear_and_of_a_rotation():
    solver, x, inside = solver_with(quadratic, (Viscosity(), Turbulence(smagorinsky=C_S)))
    rt = solver.runtime("turbulence")
    rt.before_predict()
    nu_t = rt.nu_t.to_numpy()[:len(x)]
    np.testing.assert_allclose(nu_t[inside], 2 * (C_S * L0) ** 2 * (x[inside, 1] + Y0), rtol=1e-4)
    assert rt.figures()["turbulence_max_nu_t_m2_per_s"] >= nu_t[inside].max()
    rotating, x, inside = solver_with(lambda x: 3.0 * np.stack([-x[:, 1], x[:, 0]], axis=1),
                                      (Viscosity(), Turbulence(smagorinsky=C_S)))
    rt = rotating.runtime("turbulence")
    rt.before_predict()
    assert np.abs(rt.nu_t.to_numpy()[:len(x)][inside]).max() < 1e-4 * (C_S * L0) ** 2 * 3.0  # no strain


def test_the_viscous_term_takes_the_pair_viscosity():
    solver, x, inside = solver_with(quadratic, (Viscosity(), Turbulence(smagorinsky=C_S)))
    solver.runtime("turbulence").before_predict()
    solver._predict(solver.grid.lists)
    acc = solver.acc.to_numpy()[:len(x)]
    nu = solver.physics.nu
    expected = 2 * nu + 8 * (C_S * L0) ** 2 * (x[inside, 1] + Y0)
    np.testing.assert_allclose(acc[inside, 0], expected, rtol=1e-3)
    assert np.abs(acc[inside, 1]).max() < 1e-3 * expected.max()
    laminar, x, inside = solver_with(quadratic, (Viscosity(),))
    laminar._predict(laminar.grid.lists)
    np.testing.assert_allclose(laminar.acc.to_numpy()[:len(x)][inside, 0], 2 * nu, rtol=1e-3)


def test_bad_turbulence_parameters_name_themselves():
    from tmps.scene import SceneParams

    with pytest.raises(InputError, match="smagorinsky"):
        Turbulence(smagorinsky=0.0)
    with pytest.raises(InputError, match="turbulence"):
        SceneParams(turbulence=True, viscosity=False)
    assert Gravity  # the block scenes' default effect
