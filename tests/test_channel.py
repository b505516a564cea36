"""Plane Poiseuille start-up flow in a periodic channel (scenes/poiseuille.py) against its series
solution: the viscous term, eq. (4), the no-slip walls and the periodic neighbour search together.

Fixed wall particles hold u = 0 on their centre line, half a spacing inside the wall surface, so
the channel the scheme solves is H + l0 wide: at l0 = H/20 the centreline runs 12% fast against the
channel of width H and within 2% of the channel of width H + l0, and the error falls as l0 does.
"""
import numpy as np
import pytest

from tmps.kinds import Kind
from tmps.probes import ChannelProfile
from tmps.runner import run_scene
from tmps.scene import load_scene

from conftest import SCENES


def run(tmp_path, l0, dt):
    scene = load_scene(SCENES / "poiseuille.py", [f"l0={l0}", f"dt={dt}"])
    summary = run_scene(scene, tmp_path / f"l0_{l0}", video=False)
    assert summary["status"] == "finished"
    assert summary["particles_final"]["left_domain"] == 0 and summary["ledger"]["balanced"]
    return scene, summary["probes"]


def test_series_solution_starts_at_rest_and_ends_parabolic():
    c = ChannelProfile(gap=0.01, g_x=0.08, nu=1e-4, l0=5e-4)
    y = np.linspace(0, 0.01, 11)
    np.testing.assert_allclose(c.exact(y, 0.0), 0.0, atol=2e-4 * c.u_centre)
    np.testing.assert_allclose(c.exact(y, 50.0), 0.08 * y * (0.01 - y) / 2e-4, rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def channel_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("channel")
    return {l0: run(out, l0, dt) for l0, dt in ((1e-3, 2e-4), (5e-4, 1e-4))}


@pytest.mark.slow  # two channel runs, shared
def test_error_falls_with_the_spacing(channel_runs):
    coarse, fine = (channel_runs[l0][1]["channel_rms_error"] for l0 in (1e-3, 5e-4))
    assert fine < 0.10
    assert fine < 0.6 * coarse  # first order: halving l0 halves the error


@pytest.mark.slow  # two channel runs, shared
def test_the_no_slip_line_is_the_wall_particles_centre_line(channel_runs):
    for l0, (scene, probes) in channel_runs.items():
        p = scene.params
        shifted = ChannelProfile(gap=p.gap + l0, g_x=p.g_x, nu=p.nu, l0=l0)
        u_shifted = shifted.exact([0.5 * (p.gap + l0)], probes["channel_final_t_s"])[0]
        assert probes["channel_final_u_max_m_per_s"] == pytest.approx(u_shifted, rel=0.03)
        assert probes["channel_final_u_max_m_per_s"] > 1.05 * probes["channel_final_u_max_exact_m_per_s"]


def test_free_slip_walls_let_the_channel_accelerate_as_a_plug(tmp_path):
    """With FreeSlip the walls exert no shear: from rest the whole channel takes u = g_x t, which the
    no-slip channel's near-wall layer is far from after the same 0.05 s (its shear layer sqrt(nu t)
    is 2.2 mm, four spacings)."""
    import tmps

    layers = {}
    for free_slip in (True, False):
        result = tmps.run(SCENES / "poiseuille.py", out=tmp_path / str(free_slip), t_end=0.05, free_slip=free_slip)
        assert result.status == "finished" and ("free_slip" in result.summary["effects"]) == free_slip
        fluid = result.particles["kind"] == Kind.FLUID
        u = result.particles["v"][fluid, 0]
        t = result.summary["simulated_time_s"]
        layers[free_slip] = (u, 0.08 * t)
    u, plug = layers[True]
    np.testing.assert_allclose(u, plug, rtol=2e-3)
    u, plug = layers[False]
    assert u.min() < 0.7 * plug  # the layer next to a no-slip wall lags
