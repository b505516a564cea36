"""The paired comparison of two commits (tmps.tools.paired) runs both codes in one process: against
the commit this tree is at (its code unchanged since), both states agree to the bit."""
import subprocess

import pytest

from conftest import ROOT, run_module

pytestmark = pytest.mark.slow  # two solvers warmed up and taking turns


def test_the_same_code_at_two_places_gives_the_same_state():
    changed = subprocess.run(["git", "status", "--porcelain", "tmps", "scenes"], cwd=ROOT, capture_output=True,
                             text=True)
    if changed.returncode != 0:
        pytest.skip("not a git checkout")
    if changed.stdout.strip():
        pytest.skip("tmps/ or scenes/ differ from HEAD: the two codes are not the same")
    done = run_module("tmps.tools.paired", "--base", "HEAD", "--scene", "hydrostatic", "--l0", "0.02",
                      "--chunks", "2", "--steps", "20", timeout=300)
    assert done.returncode == 0, done.stderr
    assert "same state after" in done.stdout and done.stdout.rstrip().endswith("yes"), done.stdout
    assert "| base |" in done.stdout and "| this tree |" in done.stdout


def test_two_scenes_as_whole_runs_take_turns_and_give_their_ratio():
    """``--scenes A,B``: two scenes of this tree, each as a whole run (its probes on), taking turns;
    the same scene twice costs the same within the machine's noise."""
    done = run_module("tmps.tools.paired", "--scenes", "hydrostatic,dam_break", "--set", "hydrostatic:l0=0.02",
                      "--set", "dam_break:l0=0.02", "--warmup", "0.01", "--chunks", "3", "--steps", "20", timeout=300)
    assert done.returncode == 0, done.stderr
    assert "| hydrostatic |" in done.stdout and "| dam_break |" in done.stdout
    ratio = float(done.stdout.split("median of the chunk ratios")[1].split()[0])
    assert 0.0 < ratio < 100.0
    refused = run_module("tmps.tools.paired", "--scenes", "hydrostatic", timeout=60)
    assert refused.returncode != 0 and "two scene names" in refused.stderr


def test_scene_times_runs_each_scene_as_the_command_line_does(tmp_path):
    """tmps.tools.scene_times: each scene in a fresh process from an empty folder, its wall time and
    the summary's simulated time and steps in a table and a CSV; a scene-specific --set reaches only it."""
    done = run_module("tmps.tools.scene_times", "--scenes", "hydrostatic", "--no-video", "--set", "l0=0.02",
                      "--set", "hydrostatic:t_end=0.005", "--set", "dam_break:t_end=9", "--out", tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "| `hydrostatic` |" in done.stdout and "| 50 |" in done.stdout and "finished" in done.stdout
    assert (tmp_path / "scene_times.csv").read_text().splitlines()[1].startswith("hydrostatic,")
