"""The whole step in one launch (``Solver._whole_step``) gives the same state, bit for bit, as its
stages launched one by one. That includes the steps where it stops after the prediction because
the neighbour lists broke at r*: the lists are then built again there, and the step finished, in a
second launch (``Solver._rebuild_and_finish``), or stage by stage if a list outgrew the lists there.
It includes the flume's steps where the inflow adds a column after the prediction (those run stage
by stage), and a time-step guard that sets dt on the device."""
import numpy as np
import pytest

from tmps.scene import load_scene
from tmps.solver import Solver

from conftest import SCENES


def states_after(scene, steps, at_once, snug_lists=False):
    solver = Solver(scene)
    solver.at_once = at_once
    if snug_lists:  # lists just as wide as the longest list of the start: a later build outgrows them
        solver.grid.grow(int(solver.grid.longest[None]))
        solver._rebuild()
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
        assert solver.rebuilt_at_once > 0  # and were built again, and the step finished, in a second launch
        assert solver.time == staged_solver.time and solver.dt == staged_solver.dt
    for name in ("x", "v", "p", "n", "kind", "id"):
        np.testing.assert_array_equal(whole[name], staged[name], err_msg=name)
    assert solver.ledger() == staged_solver.ledger()


@pytest.mark.slow  # two flumes compiled and stepped
def test_lists_that_outgrow_their_width_inside_the_second_launch_grow_as_in_the_stages():
    """When a list outgrows the lists inside ``_rebuild_and_finish``, the host grows them and the step
    goes on stage by stage: the same state, bit for bit, and the same growths as the stages."""
    scene = load_scene(SCENES / "dam_break.py", ["l0=0.01", "dt=2e-4"])
    staged, staged_solver, _ = states_after(scene, 400, at_once=False, snug_lists=True)
    whole, solver, _ = states_after(scene, 400, at_once=True, snug_lists=True)
    assert solver.grid.growths == staged_solver.grid.growths > 1  # the snug lists, then at least one growth
    assert solver.grid.builds == staged_solver.grid.builds
    assert solver.rebuilt_at_once > 0
    for name in ("x", "v", "p", "n", "kind", "id"):
        np.testing.assert_array_equal(whole[name], staged[name], err_msg=name)
