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
