"""Pressure smoothing (tmps/effects/pressure_smoothing.py): the neighbourhood mean it takes, what it
leaves alone (zero pressure, dummies), and the still tank it is meant to calm."""
import numpy as np
import pytest

from tmps.effects import Gravity, PressureSmoothing
from tmps.neighbours import lattice_neighbours

from helpers import lattice_block_scene, solver_with_field


def smoothed(pressures, record):
    """A perfect lattice block with the given pressures; the block's pressures after one smoothing."""
    solver, x = solver_with_field(lattice_block_scene(l0=0.01, size=0.1, effects=(Gravity(), record)), "p", pressures)
    rt = solver.runtime("pressure_smoothing")
    rt.after_pressure()
    return x, solver.particles.to_numpy()["p"][:len(x)]


def test_a_lattice_has_twelve_neighbours_within_2_1_l0():
    assert lattice_neighbours(0.021 / 0.01) == 12  # 4 at l0, 4 at sqrt(2) l0, 4 at 2 l0


def test_a_uniform_pressure_stays_and_a_checkerboard_is_flattened():
    x, p = smoothed(lambda pos: np.full(len(pos), 500.0), PressureSmoothing())
    assert np.allclose(p, 500.0, rtol=1e-5)
    # layers alternating 400 / 600 Pa: well inside the block, the mean is within 10% of the mean's 500
    x, p = smoothed(lambda pos: 500.0 + 100.0 * np.where(np.round(pos[:, 1] / 0.01 - 0.5) % 2 == 0, 1, -1),
                    PressureSmoothing())
    inside = (x[:, 0] > 0.03) & (x[:, 0] < 0.07) & (x[:, 1] > 0.03) & (x[:, 1] < 0.07)
    assert np.abs(p[inside] - 500.0).max() < 0.5 * 100.0


def test_the_blend_and_zero_pressure_are_kept():
    def layers(pos):
        return np.where(pos[:, 1] > 0.05, 0.0, 1000.0)

    x, full = smoothed(layers, PressureSmoothing(alpha=1.0))
    _, half = smoothed(layers, PressureSmoothing(alpha=0.5))
    assert np.all(full[x[:, 1] > 0.05] == 0.0) and np.all(half[x[:, 1] > 0.05] == 0.0)  # the surface stays free
    below = (x[:, 1] > 0.035) & (x[:, 1] < 0.05)  # next to the zero-pressure layer: pulled down
    assert np.all(full[below] < 1000.0)
    np.testing.assert_allclose(half[below], 0.5 * (1000.0 + full[below]), rtol=1e-5)


def test_bad_smoothing_parameters_name_themselves():
    from tmps.errors import InputError

    with pytest.raises(InputError, match="smoothing_alpha"):
        PressureSmoothing(alpha=0.0)
    with pytest.raises(InputError, match="smoothing_self_weight"):
        PressureSmoothing(self_weight=-1.0)
