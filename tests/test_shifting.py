"""Particle shifting (tmps/effects/shifting.py, Lind et al. 2012): it moves particles, never their
momentum, and it evens out a jittered lattice faster than the pressure alone (with A = 20, the top
of its range: at the default A = 2 the spread of n / n0 after 300 steps was 0.184 against 0.191)."""
import numpy as np

from tmps.effects import ParticleShifting
from tmps.kinds import Kind
from tmps.solver import Solver

from helpers import lattice_block_scene


def spread_after(effects, steps=300):
    """A block of water on a lattice jittered by 20% of l0, moving at 0.5 m/s in no gravity; the spread
    of n / n0 over its interior after ``steps`` steps, and its total momentum before and after."""
    scene = lattice_block_scene(l0=0.01, size=0.2, effects=effects)
    solver = Solver(scene)
    data = solver.particles.to_numpy()
    n = len(scene.particles)
    rng = np.random.default_rng(7)
    data["x"][:n] += (0.2 * 0.01 * rng.uniform(-1, 1, (n, 2))).astype(data["x"].dtype)
    data["v"][:n] = np.array([0.5, 0.0], dtype=data["v"].dtype)
    solver.particles.from_numpy(data)
    solver.grid.build_lists(solver.state)
    before = solver.state.snapshot()["v"].astype(np.float64).sum(0)
    for _ in range(steps):
        solver.step()
    snap = solver.state.snapshot()
    water = snap["kind"] == Kind.FLUID
    centre = snap["x"][water].mean(0)
    inner = water & np.all(np.abs(snap["x"] - centre) < 0.06, axis=1)
    return float(np.std(snap["n"][inner] / solver.n0)), before, snap["v"].astype(np.float64).sum(0), solver.ledger()


def test_shifting_evens_out_a_jittered_block_and_moves_no_momentum():
    plain, _, _, _ = spread_after(())
    shifted, before, after, ledger = spread_after((ParticleShifting(coefficient=20.0),))
    assert shifted < 0.8 * plain, (shifted, plain)
    assert np.abs(after - before).max() < 1e-3 * np.abs(before).max()  # the pressure's pairs keep it; shifting adds none
    assert ledger["balanced"]
