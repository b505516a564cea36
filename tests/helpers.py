"""Small scene builders for tests that drive the solver directly."""
import numpy as np

from tmps.effects import Gravity
from tmps.geometry import Box, lattice_particles
from tmps.scene import Physics, Scene, SceneParams


def lattice_block_scene(l0=0.01, size=0.2, effects=(Gravity(),), **param_changes) -> Scene:
    """A square block of fluid on the perfect lattice, no walls."""
    p = SceneParams(l0=l0, **param_changes)
    block = Box(0.0, 0.0, size, size)
    particles = lattice_particles(l0, p.re_over_l0, block, [block], [])
    return Scene(name="block", params=p, physics=Physics.from_params(p, u_max=1.0), effects=tuple(effects),
                 particles=particles, domain=block.grown(4 * l0), view=block)


def solver_with_field(scene, name: str, values):
    """A Solver of ``scene`` with the particles' ``name`` ("v", "p", ...) set to ``values(x)``; x in
    the solver's memory order (the first build sorts the particles by cell). Returns (solver, x)."""
    from tmps.solver import Solver

    solver = Solver(scene)
    n = len(scene.particles)
    data = solver.particles.to_numpy()
    x = data["x"][:n].astype(np.float64)
    data[name][:n] = values(x)
    solver.particles.from_numpy(data)
    return solver, x
