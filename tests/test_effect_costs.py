"""The effect-cost command (python -m tmps.tools.effect_costs) end to end, cut short: one variant
beside the reference, each in its own process, and its table."""
import pytest

from conftest import run_module


@pytest.mark.slow  # two flume processes at l0 = 10 mm
def test_one_variant_is_measured_beside_the_reference():
    done = run_module("tmps.tools.effect_costs", "--only", "particle shifting", "--l0", "0.01", "--steps", "20",
                      "--warmup", "5", "--rounds", "1", timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [line for line in done.stdout.splitlines() if line.startswith("|")]
    assert any("particle shifting" in row for row in rows) and any("reference" in row or "solver" in row for row in rows)


def test_an_unknown_variant_is_refused_before_anything_runs():
    done = run_module("tmps.tools.effect_costs", "--only", "warp drive", timeout=120)
    assert done.returncode == 2 and "--only" in done.stderr and "unknown variants" in done.stderr
