"""Hard cases stay numerically stable (tmps/tools/hardcases.py, l0 = 10 mm on the CPU).

Each case asserts: the run finishes (no blow-up: no non-finite value, no fluid faster than c or
inside a solid, checked every 20 steps by tmps.diagnostics); no particle lost from the domain; the
maximum speed below the case's stated bound; the particle ledger exact at every sample; and for
closed tanks, the energy never more than 1% above its initial value; with rigid blocks, every block
still in the tank and no contact deeper than half l0. That is KE + PE for a start
on the lattice at rest, which stores no elastic energy; particles that start closer than 0.5 l0
store a great deal of it in the equation of state (9), which the flow then turns into motion, so
there the bound holds for KE + PE + elastic energy (probes.EnergyBudget).
"""
import pytest

from tmps.tools.hardcases import CASES, run_case

pytestmark = pytest.mark.slow  # the hard cases: flume and tank runs of seconds to minutes


COMMAND_ONLY = {"long_plunging_run": "30 s of the coarse flume: 14 minutes on two slow cores"}  # python -m tmps.tools.hardcases


@pytest.mark.parametrize("name", sorted(set(CASES) - set(COMMAND_ONLY)))
def test_hard_case_stays_stable(name, tmp_path):
    case = CASES[name]
    summary = run_case(name, tmp_path)
    t_end = summary["params"]["t_end"]
    assert summary["status"] == "finished", summary["status"]  # ran to t_end: no blow-up, no early stop
    assert summary["simulated_time_s"] == pytest.approx(t_end, abs=2 * summary["params"]["dt"])
    assert summary["particles_final"]["left_domain"] == 0
    assert summary["max_speed_m_per_s"] < case.speed_bound, case.bound_reason
    assert summary["ledger"]["balanced"] and summary["probes"]["ledger_balanced_at_every_sample"]
    if case.closed:
        assert summary["probes"][case.energy_key] <= 1.01
    if case.scene == "plunging.py":  # water keeps passing over the weir
        q_in = summary["params"]["h_in"] * summary["params"]["v_in"]
        q_out = summary["probes"]["q_out_last_window_m2s"]
        if t_end >= 30:  # long enough to be steady
            assert q_out == pytest.approx(q_in, rel=0.05)
        else:
            assert q_out > 0.5 * q_in
    if "bodies_count" in summary:  # rigid blocks: they stay in the tank, apart, and out of the walls
        assert summary["bodies_largest_overlap_over_l0"] < 0.5
        for block in summary["probes"]["bodies"]["blocks"]:
            x, y = block["end_m"]
            p = summary["params"]
            assert -0.12 < x < p["wall_distance"] and 0.0 < y < p["wall_height"], block
