"""The apron below the drop (scenes/bed_protection.py, tmps/flume/apron.py): its parameters, the
fixed-bed crest of its tailwater, the blocks held until they are released, and the verdict."""
import numpy as np
import pytest

import tmps
from conftest import SCENES
from tmps.errors import InputError


@pytest.mark.parametrize("assignment, named", [
    ("block_size=0.005", "block_size"), ("block_size=0.033", "block_size"), ("block_density=0", "block_density"),
    ("block_density=-5", "block_density"), ("apron_end=1.2", "apron_end"), ("apron_start=-0.1", "apron_start"),
    ("apron_end=0.06", "apron_end"), ("body_friction=-1", "body_friction"), ("release_at=-1", "release_at"),
    ("h_out=0.2", "h_out"), ("h_out=0.1", "h_out"), ("h_weir=0.04", "h_weir"),
    ("tailwater_set_by=pump", "tailwater_set_by")])
def test_bad_apron_parameters_are_refused_naming_the_parameter(assignment, named):
    from tmps.scene import load_scene

    with pytest.raises(InputError, match=named):
        load_scene(SCENES / "bed_protection.py", [assignment])


def test_the_apron_s_crest_is_the_fixed_bed_crest_of_its_tailwater():
    """By default the weir is fixed at the crest that gave h_out over the fixed bed (the packaged
    table from the regime map), the blocks are freed at 10 s and observed to 13 s; between two
    measured tailwaters the crest is interpolated; with the controller h_out stays its target."""
    from tmps.flume.tailwater import fixed_bed_crests
    from tmps.scene import load_scene

    table = {round(float(r["target_m"]), 4): float(r["crest_m"]) for r in fixed_bed_crests()}
    assert table[0.1092] == pytest.approx(0.037804) and table[0.15] == pytest.approx(0.073813)
    p = load_scene(SCENES / "bed_protection.py", []).params  # the user's target stays h_out; its crest is derived
    assert (p.h_out, p.h_weir, p.release_at, p.t_end) == (0.1092, None, 10.0, 13.0)
    assert p.crest_guess() == pytest.approx(0.037804) and p.hold_gain == 0.0  # fixed at the fixed bed's crest
    assert p.average_time >= p.t_end  # the observation is the release to the end, not the flume's averaging
    between = load_scene(SCENES / "bed_protection.py", ["h_out=0.125"])
    assert between.params.h_out == 0.125 and between.derived["crest_m"] == pytest.approx(0.5 * (table[0.12] + table[0.13]))
    controlled = load_scene(SCENES / "bed_protection.py", ["tailwater_set_by=controller", "release_at=none", "t_end=60"])
    assert (controlled.params.h_out, controlled.params.h_weir, controlled.params.release_at) == (0.1092, None, None)
    assert "crest_m" not in controlled.derived and controlled.params.crest_guess() != pytest.approx(0.037804)
    derived = tmps.load(SCENES / "bed_protection.py", l0=0.01).describe()["derived"]  # in summary.json
    assert (derived["tailwater_set_by"], derived["h_out_target_m"], derived["crest_measured_at_l0_m"]) == (
        "fixed_bed_crest", 0.1092, 0.005) and derived["crest_m"] == pytest.approx(0.037804)


@pytest.mark.parametrize("assignment", ["v_in=1.2", "h_step=0.12", "weir_x=1.2", "inflow_profile=power"])
def test_the_fixed_bed_crest_is_refused_for_another_flume(assignment):
    """The shipped crests hold for the paper's flume only: a flood (v_in), another step, weir or
    inflow profile is refused, naming the parameter and the measured value; the same flume with its
    crest given as h_weir runs."""
    from tmps.flume.tailwater import fixed_bed_flume
    from tmps.scene import load_scene

    name = assignment.partition("=")[0]
    measured = fixed_bed_flume()[name]
    with pytest.raises(InputError, match=f"{name} = .*fixed-bed crests are measured for {name} = {measured:g}"
                       if not isinstance(measured, str) else f"{name} = .*measured for {name} = {measured}"):
        load_scene(SCENES / "bed_protection.py", [assignment])
    p = load_scene(SCENES / "bed_protection.py", [assignment, "h_out=none", "h_weir=0.05", "release_at=10"]).params
    assert p.h_weir == 0.05
    flume = load_scene(SCENES / "bed_protection.py", []).params  # the paper's flume is the measured one
    assert all(getattr(flume, k) == v for k, v in fixed_bed_flume().items())


def test_creep_is_the_last_second_s_rate_and_gives_the_next_block_to_move():
    """A block sliding at 3 mm/s, one coming back, one observed too briefly; the summary's creep and
    the unmoved block that at its creep would reach half its size (1.5 cm of a 3 cm block) first."""
    from tmps.flume.apron import time_to_move
    from tmps.probes.bodies import creep_rate

    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    assert creep_rate(t, 0.003 * t) == pytest.approx(0.003, rel=1e-9)
    assert creep_rate(t, 0.01 - 0.002 * t) == pytest.approx(-0.002, rel=1e-9)
    assert creep_rate(t[:50], 0.003 * t[:50]) is None  # half a second observed: no rate
    blocks = [{"id": 0, "size_m": 0.03, "displacement_m": 0.009, "moved": False, "creep_m_per_s": 0.003},
              {"id": 1, "size_m": 0.03, "displacement_m": 0.012, "moved": False, "creep_m_per_s": 0.001},
              {"id": 2, "size_m": 0.03, "displacement_m": 0.020, "moved": True, "creep_m_per_s": 0.010},
              {"id": 3, "size_m": 0.03, "displacement_m": 0.001, "moved": False, "creep_m_per_s": -0.001}]
    body, seconds = time_to_move(blocks)
    assert body == 0 and seconds == pytest.approx((0.015 - 0.009) / 0.003)  # block 1 would need 3 s
    assert time_to_move(blocks[2:]) == (None, None)


@pytest.mark.slow  # the flume with 15 blocks, 0.2 s: a minute and a half
def test_blocks_never_released_are_not_judged(tmp_path):
    """If the observation never began (a flow that did not settle before t_end), the blocks were
    held throughout, and the verdict says so instead of "apron held"."""
    from tmps.flume.apron import NOT_OBSERVED, verdict

    assert verdict(0, 15, released=False) == NOT_OBSERVED and verdict(0, 15) == "apron held"
    scene = tmps.load(SCENES / "bed_protection.py", l0=0.01, h_out=None, h_weir=0.05, t_end=0.2, apron_end=0.14)
    bodies = tmps.run(scene, out=tmp_path).summary["probes"]["bodies"]
    assert bodies["released_at_s"] is None and bodies["verdict"] == NOT_OBSERVED and bodies["moved"] == 0


def test_a_bad_apron_parameter_stops_the_command_line_before_anything_runs(tmp_path):
    from conftest import run_cli

    done = run_cli(SCENES / "bed_protection.py", "--set", "block_size=0.005", "--no-video", "--out", tmp_path / "out")
    assert done.returncode == 2 and "block_size" in done.stderr, done.stderr
    assert not (tmp_path / "out" / "summary.json").exists()


@pytest.mark.slow  # the flume with 15 blocks, 1.5 s with its video: two minutes
def test_the_apron_is_held_until_the_observation_and_judged_after_it(tmp_path):
    """bed_protection at 10 mm with a fixed weir and a steady test that passes at once: the blocks
    stay exactly where they were laid until the observation begins, then the verdict, per block
    its motion, and the figures; the blocks drawn in their own colour in the video."""
    from tmps.render import BODY_RED

    scene = tmps.load(SCENES / "bed_protection.py", l0=0.01, h_out=None, h_weir=0.05, steady_window=0.3,
                      steady_tolerance=1.0, average_time=0.4, t_end=1.5, fps=10.0, frame_width=640, release_at=None)
    result = tmps.run(scene, out=tmp_path, video=True)
    s = result.summary
    bodies, monitor = s["probes"]["bodies"], s["probes"]
    assert s["fluid_removed_at_start"] > 0 and bodies["count"] == 15
    assert bodies["released_at_s"] == pytest.approx(monitor["t_steady_s"])
    rows = result.table("bodies.csv")
    held = rows[rows["t_s"] < bodies["released_at_s"] - 1e-9]
    laid = {k: (b.x, b.y) for k, b in enumerate(scene.params.blocks())}
    assert len(held) > 0
    for r in held:
        assert (r["x_m"], r["y_m"]) == pytest.approx(laid[int(r["id"])], abs=1e-6) and r["u_m_per_s"] == 0.0
    blocks = bodies["blocks"]
    assert bodies["moved"] == sum(b["moved"] for b in blocks)
    assert bodies["verdict"] == ("apron held" if bodies["moved"] == 0 else "apron failed" if 2 * bodies["moved"] >= 15
                                 else f"{bodies['moved']} of 15 blocks moved")
    for b in blocks:
        assert b["moved"] == (b["largest_displacement_m"] > 0.5 * 0.03)
        assert b["t_first_motion_s"] is None or 0.0 <= b["t_first_motion_s"] <= bodies["observed_s"] + 1e-9
    assert (tmp_path / "bodies.png").exists() and (tmp_path / "figure.png").exists()
    import imageio.v2 as imageio

    frame = imageio.mimread(tmp_path / "bed_protection.mp4")[-1].astype(int)
    red = np.abs(frame - np.array(BODY_RED) * 255).max(axis=-1) < 40
    assert red.sum() > 100  # the blocks, in their colour
