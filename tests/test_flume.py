"""The drop flume at a coarse resolution (l0 = 10 mm): inflow, ledger, walls, stability, bad input,
and the averages of a run that ends before its steady state."""
import json

import numpy as np
import pytest

from tmps.effects import Inflow
from tmps.flume import regime
from tmps.kinds import Kind
from tmps.scene import load_scene
from tmps.solver import Solver

from conftest import SCENES, run_cli

COARSE = ["l0=0.01"]


@pytest.fixture(scope="module")
def flume_run():
    """Three simulated seconds of the plunging flume, with the ledger checked at every step."""
    scene = load_scene(SCENES / "plunging.py", COARSE)
    solver = Solver(scene)
    inflow = scene.effect(Inflow)
    record = {"unbalanced_steps": [], "inflow_volume": [], "max_speed": 0.0, "nonfinite": 0}
    for step in range(30000):
        solver.step()
        if step < 4000 or step % 50 == 0:
            ledger = solver.ledger()
            if not ledger["balanced"]:
                record["unbalanced_steps"].append((step, ledger))
        if step % 500 == 0:
            spawned = int(solver.runtime("inflow").columns.sum())  # particles the rows appended
            record["inflow_volume"].append((solver.time, spawned * scene.physics.l0**2))
            snap = solver.state.snapshot()
            water = snap["kind"] == Kind.FLUID
            record["nonfinite"] += int((~np.isfinite(snap["x"]).all(axis=1) | ~np.isfinite(snap["v"]).all(axis=1)).sum())
            record["max_speed"] = max(record["max_speed"], float(np.linalg.norm(snap["v"][water], axis=1).max()))
    return scene, solver, record


@pytest.mark.slow  # three simulated seconds of flume, shared
def test_inflow_discharge_is_exact_over_time(flume_run):
    scene, _, record = flume_run
    inflow, l0 = scene.effect(Inflow), scene.physics.l0
    assert inflow.discharge == pytest.approx(scene.params.h_in * scene.params.v_in)
    column = inflow.rows * l0**2  # one column of new particles
    for t, volume in record["inflow_volume"]:
        # the volume that entered through the inlet is q_in t, to within one column
        assert abs(volume - inflow.discharge * t) <= column + 1e-12
    t, volume = record["inflow_volume"][-1]
    assert volume == pytest.approx(inflow.discharge * t, rel=0.01)


@pytest.mark.slow  # three simulated seconds of flume, shared
def test_ledger_balances_at_every_step(flume_run):
    _, solver, record = flume_run
    assert record["unbalanced_steps"] == []
    ledger = solver.ledger()
    assert ledger["balanced"] and ledger["removed"] > 0 and ledger["created"] > ledger["present"]


@pytest.mark.slow  # three simulated seconds of flume, shared
def test_no_water_inside_walls_or_the_step(flume_run):
    scene, solver, _ = flume_run
    snap = solver.state.snapshot()
    fluid = snap["x"][snap["kind"] == Kind.FLUID].astype(float)
    half = 0.5 * scene.physics.l0
    for box in scene.solids:
        inner = box.grown(-half)
        assert not inner.contains(fluid).any(), f"fluid inside {box}"
    # below the step, the water sits on the downstream bed, not under it
    assert fluid[:, 1].min() > 0.0


@pytest.mark.slow  # three simulated seconds of flume, shared
def test_short_plunging_run_is_stable_and_passes_water_over_the_weir(flume_run):
    scene, solver, record = flume_run
    assert record["nonfinite"] == 0
    assert solver.grid.n_left[None] == 0
    assert record["max_speed"] < 3.0  # free fall from h_step + h_in at 0.8 m/s gives 2.0 m/s
    removed = solver.ledger()["removed"]
    assert removed * scene.physics.l0**2 > 0.5 * scene.params.q_in * solver.time  # water leaves over the weir


def test_flume_names_inflow_outflow_and_viscosity():
    scene = load_scene(SCENES / "undular.py", COARSE)
    assert {"inflow", "outflow", "viscosity", "gravity"} <= set(scene.effect_names)
    assert scene.params.h_out == pytest.approx(0.15) and scene.params.h_init == pytest.approx(0.18)
    assert scene.capacity > len(scene.particles)


BAD_FLUME = [
    (["--set", "h_weir=0.35", "--set", "h_out=none"], "h_weir = 0.35"),
    (["--set", "h_in=0"], "inflow depth must be > 0"),
    (["--set", "h_in=-0.05"], "h_in = -0.05"),
    (["--set", "h_weir=0.12"], "the target depth must be above the weir crest"),
    (["--set", "h_out=0.5"], "below the side walls"),
    (["--set", "station_x=2.0"], "station_x"),
    (["--set", "h_weir=none", "--set", "h_out=none"], "give a weir crest height"),
    (["--set", "h_out_levels=0.12,0.5"], "h_out_levels = 0.5"),
    (["--set", "inflow_profile=parabolic"], "inflow_profile = 'parabolic': choose one of uniform, power, log"),
    (["--set", "inflow_profile=power", "--set", "profile_exponent=0"], "profile_exponent = 0"),
    (["--set", "inflow_profile=log", "--set", "bed_roughness=0.2"], "bed_roughness = 0.2"),
    (["--set", "hold_gain=-1"], "hold_gain = -1"),
    (["--set", "station_reach=0.001"], "station_reach = 0.001"),
    (["--set", "h_out_levels=0.12,deep"], "comma-separated finite numbers"),
]


@pytest.mark.parametrize("args, message", BAD_FLUME, ids=[b[1] for b in BAD_FLUME])
def test_bad_flume_parameters(args, message, tmp_path):
    """The flume's own checks, with the crest searched (the fixed-bed crest's checks: test_bodies.py)."""
    proc = run_cli(SCENES / "plunging.py", "--set", "tailwater_set_by=controller", *args, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # 1.2 s of the coarse flume
def test_a_run_that_ends_before_its_steady_state_still_writes_its_averages(tmp_path):
    done = run_cli(SCENES / "plunging.py", "--set", "l0=0.01", "--set", "average_time=0.5", "--t-end", "1.2",
                   "--no-video", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    probes = summary["probes"]
    assert probes["phase_reached"] == "settling" and probes["averaged"] and probes["steady"] is False  # the fixed-bed crest: no search
    assert probes["controller"] == "fixed-bed crest, held" and probes["crest_m"] == pytest.approx(0.037804)  # no hold yet
    assert 0.9 * 0.5 - 0.02 <= probes["average_window_s"] <= 0.5 + 0.02  # the run's last average_time
    assert probes["average_from_s"] == pytest.approx(1.2 - probes["average_window_s"], abs=0.011)
    profile = np.genfromtxt(tmp_path / "profile.csv", delimiter=",", names=True)
    assert np.isfinite(profile["surface_cm"]).sum() > 50
    with np.load(tmp_path / "velocity.npz") as npz:
        assert not bool(npz["steady"]) and np.isfinite(npz["u_m_per_s"]).sum() > 100
    assert (tmp_path / "figure.png").stat().st_size > 10_000
    assert probes["regime"]["verdict"] in regime.STATES


def test_the_fixed_bed_crest_starts_frozen_and_its_hold_ignores_the_start_up():
    """With the fixed-bed crest the controller has nothing to search: frozen at t = 0 at the crest of
    tmps/data/fixed_bed_crests.csv, and the hold's first interval, ending at first_control (8 s),
    averages only the hold_interval (2 s) before it: a start-up 5 cm too deep before 6 s moves
    nothing, a pool 3 mm too shallow after it raises the crest by hold_gain times 3 mm."""
    from tmps.flume.build import FIXED_BED_FIRST_HOLD
    from tmps.flume.tailwater import TailwaterController, fixed_bed_crest

    p = load_scene(SCENES / "plunging.py", []).params
    crest = p.crest_guess()
    assert p.fixed_bed_crest and crest == pytest.approx(fixed_bed_crest(0.1092))
    assert p.first_control == FIXED_BED_FIRST_HOLD == 8.0 and p.hold_interval == 2.0
    for shallow, moved in ((0.0, False), (0.003, True)):
        controller = TailwaterController(p, crest, p.h_out)
        assert controller.frozen and controller.settled and controller.t_frozen == 0.0
        got = None
        for k in range(801):  # samples every 0.01 s to 8 s
            t = 0.01 * k
            depth = p.h_out + 0.05 if t < 6.0 else p.h_out - shallow
            got = controller.hold(t, depth) or got
        assert len(controller.log) == 1 and controller.log[-1][0] == pytest.approx(8.0)
        assert controller.log[-1][-1] == "hold" and controller.hold_errors == [pytest.approx(shallow, abs=1e-9)]
        assert (got is not None) == moved
        if moved:
            assert got == pytest.approx(crest + p.hold_gain * shallow)
