"""Checkpoint and resume; blow-up detection with the last good state written."""
import json

import imageio.v2 as imageio
import numpy as np
import pytest

from conftest import SCENES, run_cli


def load(path):
    with np.load(path) as npz:
        return {k: npz[k] for k in npz.files}


# three blocks below a 5 cm weir at l0 = 1 cm, free from the start: the apron of tests/test_vtk.py and
# tests/test_bed_protection.py, so that their runs share compiled kernels (Taichi's offline cache)
APRON = ["--set", "h_out=none", "--set", "h_weir=0.05", "--set", "apron_end=0.14", "--set", "release_at=0"]


@pytest.mark.parametrize("scene, extra", [("dam_break.py", ["--fp64"]), pytest.param("plunging.py", [], marks=pytest.mark.slow),
                                          pytest.param("plunging.py", ["--set", "inflow_profile=log", "--set",
                                                                       "tailwater_set_by=controller"], marks=pytest.mark.slow),
                                          pytest.param("bed_protection.py", APRON,
                                                       marks=pytest.mark.slow), pytest.param(
    "hydrostatic.py", ["--set", "close_pairs=4", "--set", "collision=true", "--set", "time_step_guard=adapt", "--set", "dt=2e-4"],
    marks=pytest.mark.slow), pytest.param("sand_tank.py", ["--set", "column_width=0.1", "--set", "sand_depth=0.1"],
                                          marks=pytest.mark.slow),
    pytest.param("floating_box.py", ["--set", "pressure_gradient=hydrostatic_reference", "--set", "body_film=drain",
                                     "--set", "body_density=1500", "--set", "body_y=0.05", "--set", "body_height=0.06"],
                 marks=pytest.mark.slow)],
                         ids=["dam_break_f64", "plunging_f32", "plunging_log_inflow_f32", "apron_of_blocks_f32",
                              "compressed_tank_guard_collision_f32", "collapsing_sand_f32",
                              "sinking_box_hydrostatic_reference_f32"])
def test_resumed_run_equals_an_uninterrupted_one(scene, extra, tmp_path):
    common = [SCENES / scene, "--set", "l0=0.01", "--no-video", "--checkpoint-every", "0.02", *extra]
    straight = run_cli(*common, "--t-end", "0.04", "--out", tmp_path / "straight")
    first = run_cli(*common, "--t-end", "0.02", "--out", tmp_path / "first")
    assert straight.returncode == 0 and first.returncode == 0, straight.stderr + first.stderr
    resumed = run_cli(*common, "--t-end", "0.04", "--resume", tmp_path / "first" / "checkpoint.npz",
                      "--out", tmp_path / "resumed")
    assert resumed.returncode == 0, resumed.stderr
    a, b = load(tmp_path / "straight" / "checkpoint.npz"), load(tmp_path / "resumed" / "checkpoint.npz")
    steps = a["scalars"][1]
    assert steps == b["scalars"][1] and (steps == 400 if "time_step_guard=adapt" not in extra else steps > 200)
    np.testing.assert_array_equal(a["particle_id"], b["particle_id"])
    np.testing.assert_array_equal(a["particle_x"], b["particle_x"])  # bit for bit
    np.testing.assert_array_equal(a["particle_v"], b["particle_v"])
    np.testing.assert_array_equal(a["scalars"], b["scalars"])
    summary = json.loads((tmp_path / "resumed" / "summary.json").read_text())
    assert summary["resumed_from"].endswith("checkpoint.npz") and summary["steps"] == steps
    if "bodies_count" in summary:  # the blocks, released at the start, moved alike
        straight_summary = json.loads((tmp_path / "straight" / "summary.json").read_text())
        assert summary["bodies_final_x_m"] == straight_summary["bodies_final_x_m"]
        assert summary["bodies_final_theta_rad"] == straight_summary["bodies_final_theta_rad"]
        assert (tmp_path / "resumed" / "bodies.csv").read_text() == (tmp_path / "straight" / "bodies.csv").read_text()


def test_damaged_or_mismatched_checkpoints_are_refused(tmp_path):
    base = [SCENES / "hydrostatic.py", "--set", "l0=0.02", "--no-video"]
    made = run_cli(*base, "--t-end", "0.005", "--checkpoint-every", "0.005", "--out", tmp_path / "a")
    assert made.returncode == 0, made.stderr
    good = tmp_path / "a" / "checkpoint.npz"
    broken = tmp_path / "broken.npz"
    broken.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    cases = [
        (broken, base, "damaged"),
        (tmp_path / "none.npz", base, "no such checkpoint"),
        (good, [SCENES / "dam_break.py", "--set", "l0=0.02", "--no-video"], "written by scene 'hydrostatic'"),
        (good, base + ["--set", "depth=0.1"], "parameters differ from this run's in depth"),
        (good, base + ["--fp64"], "written in f32"),
    ]
    for path, args, message in cases:
        proc = run_cli(*args, "--resume", path, "--out", tmp_path / "out")
        assert proc.returncode == 2, (message, proc.stderr)
        assert message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
        assert not (tmp_path / "out").exists()


def test_a_time_step_ten_times_too_large_is_caught_and_reported(tmp_path):
    # c dt / l0 = 1.5: the acoustic Courant number is far above 1
    proc = run_cli(SCENES / "hydrostatic.py", "--set", "l0=0.01", "--set", "dt=1e-3", "--set", "fps=100",
                   "--set", "frame_width=320", "--t-end", "1.0", "--out", tmp_path)
    assert proc.returncode == 3, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"].startswith("stopped: blow-up at step")
    details = summary["stop_details"]
    for key in ("step", "time_s", "reason", "particle_id", "x_m", "y_m", "speed_m_per_s"):
        assert key in details
    assert details["time_s"] < 1.0
    assert "blow-up" in proc.stdout
    last_good = load(tmp_path / "last_good.npz")
    assert np.isfinite(last_good["particle_x"]).all()
    assert last_good["scalars"][1] < details["step"]
    frames = sum(1 for _ in imageio.get_reader(tmp_path / "hydrostatic.mp4", format="FFMPEG"))
    assert frames == summary["video_frames"] > 0
