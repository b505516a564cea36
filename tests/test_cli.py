"""Every scene runs from the command line; every bad input gets one clear message and exit code 2."""
import json
import os
import signal
import subprocess
import sys
import time

import imageio.v2 as imageio
import pytest

from conftest import ROOT, SCENES, run_cli

# bed_protection runs from the command line in tests/test_vtk.py and tests/test_bed_protection.py
ALL_SCENES = sorted(p for p in SCENES.glob("*.py") if not p.name.startswith("_") and p.stem != "bed_protection")
# the bodies' kernels take most of a minute to compile: the scenes with bodies run in the slow tier
SLOW_SCENES = ("floating_box",)


@pytest.mark.parametrize("scene", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW_SCENES else p
                                   for p in ALL_SCENES], ids=lambda p: p.stem)
def test_every_scene_runs_a_few_steps(scene, tmp_path):
    coarse = [] if scene.stem == "poiseuille" else ["--set", "l0=0.01"]  # the 1 cm channel is 20 l0 wide already
    proc = run_cli(scene, "--t-end", "0.002", *coarse, "--no-video", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert summary["steps"] == 20
    for key in ("params", "lattice", "particles_initial", "ledger", "wall_time_s", "ns_per_particle_step",
                "max_speed_m_per_s", "max_courant_flow", "min_n_over_n0", "max_n_over_n0"):
        assert key in summary
    assert "ns_per_particle_step" in proc.stdout


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD_INPUTS = [(SCENES / "hydrostatic.py", args, message) for args, message in [
    (["--set", "nosuch=1"], "unknown parameter"),
    (["--set", "l0=abc"], "expected a finite number"),
    (["--set", "l0"], "expected name=value"),
    (["--set", "l0=-0.01"], "l0 = -0.01"),
    (["--set", "l0=0"], "must be > 0"),
    (["--set", "dt=0"], "dt = 0.0"),
    (["--set", "c=-3"], "c = -3.0"),
    (["--set", "re_over_l0=1.0"], "r_e must be larger than l0"),
    (["--set", "viscosity=maybe"], "expected true or false"),
    (["--set", "c=10", "--set", "mach=0.1"], "set one of them"),
    (["--set", "depth=0.5"], "wall_height"),
    (["--set", "g_x=1e6"], "g_x = 1000000.0"),
]] + [(SCENES / "poiseuille.py", args, message) for args, message in [
    (["--set", "l0=0.0003"], "whole number of l0"),
    (["--set", "viscosity=false"], "viscosity = False"),
    (["--set", "g_x=0"], "g_x = 0.0"),
    (["--set", "columns=4"], "columns = 4"),
]] + [(SCENES / "plunging.py", args, message) for args, message in [
    (["--set", "back_wall_top=0.12"], "back_wall_top = 0.12"),
    (["--set", "back_wall_top=0.5"], "no higher than the side walls"),
]]


@pytest.mark.parametrize("scene, args, message", BAD_INPUTS, ids=[f"{b[0].stem}: {b[2]}" for b in BAD_INPUTS])
def test_bad_parameter_is_refused_before_anything_runs(scene, args, message, tmp_path):
    proc = run_cli(scene, *args, "--out", tmp_path / "out")
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_missing_scene_file(tmp_path):
    proc = run_cli(tmp_path / "nosuch.py")
    assert proc.returncode == 2 and "does not exist" in proc.stderr and "Traceback" not in proc.stderr


def test_scene_file_without_entry_point(tmp_path):
    scene = write(tmp_path, "empty.py", "x = 1\n")
    proc = run_cli(scene)
    assert proc.returncode == 2 and "must define `Params`" in proc.stderr and "Traceback" not in proc.stderr


def test_broken_scene_file(tmp_path):
    scene = write(tmp_path, "broken.py", "import nosuchmodule\n")
    proc = run_cli(scene)
    assert proc.returncode == 2 and "failed to load" in proc.stderr and "Traceback" not in proc.stderr


def test_help_params_lists_every_parameter_per_effect_with_default_range_and_meaning():
    """``--help-params`` prints the scene's own parameters (with the comment beside each in its class),
    those every scene has, and each effect's as its module declares them, marked on or off; exit 0
    without running. A bad --set beside it is refused as usual."""
    from dataclasses import fields

    from tmps.effects.bodies import RigidBodies
    from tmps.scene import SceneParams

    done = run_cli("bed_protection", "--help-params")
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "effect bodies (tmps.effects.bodies): on in this scene" in out
    assert "effect turbulence (tmps.effects.turbulence): off in this scene" in out
    for q in RigidBodies.parameters:  # name, default, range and help from the effect's own module
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [q.name])
        assert str(q.default) in line and q.allowed() in line and q.help in line, line
    assert "side of the square blocks [m]" in out and "FlumeParams (tmps.flume.build)" in out
    listed = {ln.split()[0] for ln in out.splitlines() if ln.startswith("  ")}
    assert {f.name for f in fields(SceneParams)} <= listed  # every parameter every scene has
    assert "Starting on arch" not in done.stdout + done.stderr  # nothing ran: Taichi was never initialised
    bad = run_cli("bed_protection", "--help-params", "--set", "block_size=-1")
    assert bad.returncode == 2 and "block_size" in bad.stderr


def test_help():
    proc = run_cli("--help")
    assert proc.returncode == 0
    for flag in ("--set", "--arch", "--fp64", "--t-end", "--out", "--no-video"):
        assert flag in proc.stdout


@pytest.mark.slow  # a flume with its video, stopped
def test_ctrl_c_leaves_a_playable_video_and_an_interrupted_summary(tmp_path):
    cmd = [sys.executable, "-m", "tmps", str(SCENES / "dam_break.py"), "--set", "l0=0.01", "--set", "fps=200",
           "--set", "frame_width=320", "--t-end", "5", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    partial = tmp_path / ".dam_break.partial.mp4"
    deadline = time.time() + 120
    while time.time() < deadline and not (partial.exists() and partial.stat().st_size > 20000):
        time.sleep(0.2)
    assert partial.exists(), "the run never started writing frames"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["status"] == "interrupted"
    assert 0 < summary["simulated_time_s"] < 5
    reader = imageio.get_reader(tmp_path / "dam_break.mp4", format="FFMPEG")
    frames = sum(1 for _ in reader)
    reader.close()
    assert frames == summary["video_frames"] > 0
    assert not partial.exists()

