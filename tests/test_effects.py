"""Effects a scene does not name are neither built, compiled nor launched."""
import subprocess
import sys
import textwrap

from tmps.effects import Gravity, Periodic, Viscosity
from tmps.solver import Solver

from conftest import ROOT, SCENES
from helpers import lattice_block_scene

PROFILE = textwrap.dedent("""
    import sys
    import taichi as ti
    from tmps import runtime
    from tmps.scene import load_scene
    from tmps.solver import Solver
    runtime.init("cpu", kernel_profiler=True)
    staged = sys.argv[1] == "staged"  # each stage launched on its own, as when they are timed
    solver = Solver(load_scene(sys.argv[2], sys.argv[3:]))
    if staged:
        solver.time_stages()
    for _ in range(10):
        solver.step()
    ti.sync()
    ti.profiler.print_kernel_profiler_info()  # one row per launched kernel task, its name last
""")


def launched_kernels(*assignments, staged=False, scene="hydrostatic.py"):
    proc = subprocess.run([sys.executable, "-c", PROFILE, "staged" if staged else "whole",
                           str(SCENES / scene), "l0=0.02", *assignments],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return [line.split("]")[-1].strip() for line in proc.stdout.splitlines() if line.startswith("[") and "%" in line]


def neighbour_passes(names, kernel):
    """The kernel's parallel loops: on the CPU only the neighbour sums run in parallel."""
    return [name for name in names if name.startswith(kernel) and "range_for" in name]


def test_scene_without_viscosity_launches_no_viscosity_work():
    # the whole step in one launch: the Laplacian (4), number density (10) and the pressure gradient (3)
    assert len(neighbour_passes(launched_kernels("viscosity=true"), "_whole_step")) == 3
    assert len(neighbour_passes(launched_kernels("viscosity=false"), "_whole_step")) == 2
    # each stage launched on its own
    without = launched_kernels("viscosity=false", staged=True)
    with_viscosity = launched_kernels("viscosity=true", staged=True)
    assert len(neighbour_passes(with_viscosity, "_predict")) == 1  # the Laplacian (4): the probe can see it
    assert neighbour_passes(without, "_predict") == []
    assert neighbour_passes(without, "_density_and_pressure") and neighbour_passes(without, "_correct")
    assert not any(name.startswith("_whole_step") for name in with_viscosity + without)


def test_effects_not_named_compile_no_kernel():
    plain = launched_kernels("viscosity=false")
    colliding = launched_kernels("viscosity=false", "collision=true", "time_step_guard=adapt", "pressure_smoothing=true",
                                 "extrapolated_wall_pressure=true", "surface_test=true")
    assert not any("collide" in name for name in plain)
    assert any("collide" in name for name in colliding)
    assert not any("_smooth" in name for name in plain) and any("_smooth" in name for name in colliding)
    assert not any("_start" in name for name in plain) and any("_start" in name for name in colliding)
    assert not any("_extrapolate" in name for name in plain) and any("_extrapolate" in name for name in colliding)
    assert not any("_retest" in name for name in plain) and any("_retest" in name for name in colliding)
    viscous, turbulent = launched_kernels("viscosity=true"), launched_kernels("viscosity=true", "turbulence=true")
    assert not any("_eddy_viscosity" in name for name in viscous) and any("_eddy_viscosity" in name for name in turbulent)
    referenced = launched_kernels("viscosity=false", "pressure_gradient=hydrostatic_reference")  # tmps/effects/hydrostatic_reference.py
    assert any(name.startswith("_levels") for name in referenced)
    assert not any(name.startswith("_levels") for name in plain + colliding + turbulent)
    sandy = launched_kernels("sand_depth=0.04", scene="sand_tank.py")  # the sand bed (tmps/effects/sand.py)
    for kernel in ("_advance_stress", "_divergence", "_phase_pressure", "_surface"):
        assert not any(name.startswith(kernel) for name in plain + colliding + turbulent), kernel
        assert any(name.startswith(kernel) for name in sandy), kernel


def test_the_pressure_form_and_the_shifting_add_their_passes_only_where_named():
    plain = launched_kernels("viscosity=false")
    assert not any("_least" in name or "_shift" in name for name in plain)
    # in the one-launch step: number density, (3), and the local minimum of P before (3)
    assert len(neighbour_passes(launched_kernels("viscosity=false", "pressure_gradient=local_minimum"), "_whole_step")) == 3
    shifted = launched_kernels("viscosity=false", "particle_shifting=true", staged=True)
    assert len(neighbour_passes(shifted, "_shift_kernel")) == 2  # the concentration's gradient, then the move


def test_flags_follow_the_scene():
    plain = Solver(lattice_block_scene(effects=(Gravity(),)))
    viscous = Solver(lattice_block_scene(effects=(Gravity(), Viscosity())))
    assert not plain.viscosity and viscous.viscosity
    assert plain.gravity and viscous.gravity
    assert plain.runtimes == [] and plain.guard is None  # nothing built for effects not named


def test_without_gravity_a_lattice_at_rest_stays_at_rest():
    solver = Solver(lattice_block_scene(effects=()))
    start = solver.state.snapshot()
    before = start["x"][start["id"].argsort()]
    for _ in range(20):
        solver.step()
    snap = solver.state.snapshot()
    assert abs(snap["x"][snap["id"].argsort()] - before).max() < 1e-7


def test_body_force_along_x_carries_a_periodic_block_across_the_seam_unchanged():
    """g_x alone on a block that fills one period: it translates as a whole (u = g_x t), wraps round
    the seam, and every particle keeps its number density."""
    import numpy as np

    from tmps.geometry import Box, lattice_particles
    from tmps.scene import Physics, Scene, SceneParams

    p = SceneParams(l0=0.01, g=0.0, g_x=20.0, viscosity=False, dt=2e-4)
    block = Box(0.0, 0.0, 0.2, 0.1)
    particles = lattice_particles(p.l0, p.re_over_l0, Box(0.0, 0.0, 0.195, 0.1), [block], [])
    scene = Scene(name="periodic block", params=p, physics=Physics.from_params(p, u_max=1.0),
                  effects=p.effects(Periodic()), particles=particles, domain=Box(0.0, -0.05, 0.2, 0.15),
                  view=block)
    assert scene.effect_names == ["gravity", "periodic"]
    solver = Solver(scene)
    assert solver.grid.periodic and not Solver(lattice_block_scene()).grid.periodic
    n_start = solver.state.snapshot()
    n_start = n_start["n"][n_start["id"].argsort()]
    for _ in range(500):
        solver.step()
    snap = solver.state.snapshot()
    order = snap["id"].argsort()
    t = solver.time
    assert len(snap["id"]) == len(particles) and solver.counts()["left_domain"] == 0
    np.testing.assert_allclose(snap["v"][:, 0], p.g_x * t, rtol=1e-4)
    np.testing.assert_allclose(snap["v"][:, 1], 0.0, atol=1e-4 * p.g_x * t)  # f32 round-off of the 2 m/s translation
    assert np.all((snap["x"][:, 0] >= 0.0) & (snap["x"][:, 0] < 0.2))
    steps = solver.steps  # symplectic Euler (u first, then r with the new u): g dt^2 N (N + 1) / 2
    shift = (particles.positions[:, 0] + p.g_x * p.dt**2 * steps * (steps + 1) / 2) % 0.2
    np.testing.assert_allclose(snap["x"][order, 0], shift, atol=1e-4)
    # a neighbour missed or counted twice at the seam changes n by its weight, >= 1.7% of n0 here
    np.testing.assert_allclose(snap["n"][order], n_start, rtol=1e-3)
    assert 0.5 * p.g_x * t * t > 0.09  # carried almost half a period: most particles crossed the seam
