"""The whole step in one launch (``Solver._whole_step``) gives the same state, bit for bit, as its
stages launched one by one, including the steps where it stops after the prediction because the
neighbour lists broke at r*, and the flume's steps where the inflow adds a column after the
prediction (those run stage by stage), and with a time-step guard that sets dt on the device."""
import numpy as np
import pytest

from tmps.scene import load_scene
from tmps.solver import Solver

from conftest import SCENES


def states_after(scene, steps, at_once):
    solver = Solver(scene)
    solver.at_once = at_once
    rebuilds_at_rstar = 0
    for _ in range(steps):
        builds = solver.grid.builds
        held = solver.lists_hold()
        solver.step()
        rebuilds_at_rstar += solver.grid.builds - builds - (0 if held else 1)
    snap = solver.state.snapshot(vacant=True)
    return snap, solver, rebuilds_at_rstar


@pytest.mark.parametrize("scene_file, settings, steps", [
    ("dam_break.py", ["l0=0.01", "dt=2e-4"], 400),
    ("dam_break.py", ["l0=0.01", "dt=1e-3", "time_step_guard=adapt"], 150),  # dt set on the device
    ("plunging.py", ["l0=0.01"], 300),
])
def test_one_launch_equals_the_stages_launched_one_by_one(scene_file, settings, steps):
    scene = load_scene(SCENES / scene_file, settings)
    staged, staged_solver, _ = states_after(scene, steps, at_once=False)
    whole, solver, rebuilds_at_rstar = states_after(scene, steps, at_once=True)
    assert staged_solver.whole_steps == 0
    assert 0 < solver.whole_steps < steps  # most steps in one launch, some stage by stage
    if scene_file == "dam_break.py":
        assert rebuilds_at_rstar > 0  # the lists broke at r* inside a one-launch step
        assert solver.time == staged_solver.time and solver.dt == staged_solver.dt
    for name in ("x", "v", "p", "n", "kind", "id"):
        np.testing.assert_array_equal(whole[name], staged[name], err_msg=name)
    assert solver.ledger() == staged_solver.ledger()
