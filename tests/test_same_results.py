"""The step with neighbour lists computes what the step that re-binned every step computed.

The reference (tests/data/step_reference*.npz, step_reference.json) was recorded with
tests/record_step_reference.py on the step before the neighbour lists: every step then
re-binned and re-sorted all particles, so the order of every neighbour sum differs from today's
(the lists keep the order of their last build). A change of summation order alone moves results
by round-off, which E-MPS's stiff pressure (9) amplifies; that spread was measured by running the
recorder with the neighbour sums in other orders (on the re-binning step: rows of cells reversed, particles
within a cell in descending order, both; on the list step: each list summed backwards, the lists
built with the rows reversed, both), and the largest difference of each figure between any two of
those seven runs is the "spread" in step_reference.json.

- 100 steps, f64: positions within 1e-6 m and velocities within 1e-5 m/s of the reference (the
  summation-order spread is 2e-16 m and 2e-13 m/s there, so this is a check of the arithmetic).
- 100 steps, f32: positions within 1e-6 m (the spread is 1.2e-7 m). Velocities: a change of
  summation order alone moves them by up to 4.2e-5 m/s in the dam break and 1.2e-4 m/s in the flume
  after 100 f32 steps (15% of the dam break's particles by more than 1e-5 m/s), so they are held to
  the measured spread of each case, not to 1e-5 m/s.
- A whole dam break (to T = 3.2) and three seconds of the coarse flume, f32: the figures a user
  reads (the front at the experiment's times, the ledger, the extremes of n / n0, the maximum speed,
  the tailwater depth, the crest, the outflow) within the spread.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
import record_step_reference as recorder

pytestmark = pytest.mark.slow  # whole runs against the recorded reference

DATA = ROOT / "tests" / "data"
REFERENCE = json.loads((DATA / "step_reference.json").read_text())
POSITION_TOLERANCE = 1e-6  # m
VELOCITY_TOLERANCE_F64 = 1e-5  # m/s


def compare_short(got, ref, velocity_tolerance):
    for name in recorder.SHORT:
        np.testing.assert_array_equal(got[f"{name}_id"], ref[f"{name}_id"], err_msg=name)
        assert int(got[f"{name}_steps"]) == int(ref[f"{name}_steps"]), name
        dx = np.abs(got[f"{name}_x"] - ref[f"{name}_x"]).max()
        dv = np.abs(got[f"{name}_v"] - ref[f"{name}_v"]).max()
        assert dx <= POSITION_TOLERANCE, f"{name}: positions differ by {dx:.3g} m"
        limit = velocity_tolerance[name] if isinstance(velocity_tolerance, dict) else velocity_tolerance
        assert dv <= limit, f"{name}: velocities differ by {dv:.3g} m/s (allowed {limit:.3g})"


def test_100_steps_in_f32_agree_with_the_rebinning_step(tmp_path):
    with np.load(DATA / "step_reference.npz") as npz:
        ref = {k: npz[k] for k in npz.files}
    got = recorder.short_states(tmp_path, recorder.REFERENCE_SETTINGS)
    spread = REFERENCE["spread"]["short_f32_velocity_m_per_s"]
    compare_short(got, ref, {name: spread[name] for name in recorder.SHORT})


def test_100_steps_in_f64_agree_with_the_rebinning_step(tmp_path):
    out = tmp_path / "f64.npz"  # a process of its own: Taichi initialises once per process
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "record_step_reference.py"), "--fp64",
                           "--reference-settings", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    with np.load(DATA / "step_reference_f64.npz") as a, np.load(out) as b:
        compare_short({k: b[k] for k in b.files}, {k: a[k] for k in a.files}, VELOCITY_TOLERANCE_F64)


@pytest.fixture(scope="module")
def long_figures(tmp_path_factory):
    return recorder.long_figures(tmp_path_factory.mktemp("long"), recorder.REFERENCE_SETTINGS)


@pytest.mark.parametrize("case", ["dam_break", "flume"])
def test_whole_runs_agree_within_the_summation_order_spread(long_figures, case):
    ref, spread, got = REFERENCE["reference"][case], REFERENCE["spread"][case], long_figures[case]
    assert got["ledger_balanced"] and got["steps"] == ref["steps"]
    assert got["ledger_created"] == ref["ledger_created"]
    for key, allowed in spread.items():
        a, b = np.asarray(got[key], float), np.asarray(ref[key], float)
        assert np.all(np.abs(a - b) <= allowed), f"{case} {key}: {a} against {b} (spread {allowed})"
