"""The regime rule (tmps.flume.regime.classify), the crest finder (surface_crests) and the verdict over
windows on synthetic time-averaged fields: a jet on the bed, a jet on the surface over reversed bed
flow with a wave train, supercritical flow through the station or only below the nappe, and flows
that are none of these."""
from types import SimpleNamespace

import numpy as np
import pytest

from tmps.flume import regime as h

P = SimpleNamespace(v_in=0.8, station_x=1.0, g=9.81)
Q = 0.04  # the paper's 400 cm^2/s
X = np.arange(-0.295, 1.40, h.BIN)  # profile bin centres, as FlumeMonitor's
XC = np.arange(-0.095, 1.40, h.BIN)  # velocity cell centres
YC = np.arange(0.005, 0.30, h.BIN)
DEPTH = 0.12


def field(bed_u, top_u, middle_u=0.0, depth=DEPTH):
    """u over the cells: bed_u in the near-bed layer, top_u in the upper layer, middle_u between,
    NaN above the surface."""
    u = np.full((len(XC), len(YC)), middle_u)
    u[:, YC < h.NEAR_BED_DEPTH] = bed_u
    u[:, YC > (1.0 - h.UPPER_FRACTION) * depth] = top_u
    u[:, YC >= depth] = np.nan
    return u


def surface(amplitude=0.0, wavelength=0.2, start=0.1, depth=DEPTH):
    eta = np.full(len(X), depth)
    waves = X >= start
    eta[waves] += amplitude * np.sin(2 * np.pi * (X[waves] - start) / wavelength)
    return eta


def test_a_jet_along_the_bed_is_plunging():
    u = field(bed_u=0.5, top_u=-0.15)
    u[XC > 0.4, :2] = 0.3  # the jet slows after meeting the bed near x = 0.2 m
    u[(XC > 0.15) & (XC < 0.25), :2] = 0.6
    got = h.classify(P, Q, X, surface(), XC, YC, u)
    assert got["verdict"] == "plunging jet"
    assert got["mean_near_bed_u_x10_50cm_m_per_s"] == pytest.approx(
        np.mean(np.where((XC[(XC >= 0.1) & (XC <= 0.5)] > 0.15) & (XC[(XC >= 0.1) & (XC <= 0.5)] < 0.25), 0.6,
                         np.where(XC[(XC >= 0.1) & (XC <= 0.5)] > 0.4, 0.3, 0.5))))
    assert 15 <= got["jet_meets_bed_x_cm"] <= 25
    assert got["min_upper_layer_u_x15_35cm_m_per_s"] == pytest.approx(-0.15)
    assert got["surface_crest_count"] == 0


def test_a_surface_jet_over_reversed_bed_flow_with_waves_is_undular():
    got = h.classify(P, Q, X, surface(amplitude=0.01), XC, YC, field(bed_u=-0.1, top_u=0.4))
    assert got["verdict"] == "undular jump"
    assert got["min_near_bed_u_x25_45cm_m_per_s"] == pytest.approx(-0.1)
    assert got["surface_crest_count"] >= 3


@pytest.mark.parametrize("bed_u, top_u, why", [
    (0.2, 0.2, "neither layer faster"),
    (0.1, 0.4, "surface jet but the bed flows forward"),
    (0.5, 0.45, "bed faster by less than the margin"),
    (0.1, 0.0, "bed faster, but slower than the jet speed"),
])
def test_flows_that_are_neither_are_transitional(bed_u, top_u, why):
    assert h.classify(P, Q, X, surface(), XC, YC, field(bed_u, top_u))["verdict"] == "transitional", why


def test_the_rule_text_and_keys_follow_the_constants():
    got = h.classify(P, Q, X, surface(), XC, YC, field(0.5, 0.0))
    assert f"{h.MARGIN:g} v_in" in got["rule"] and f"lowest {100 * h.NEAR_BED_DEPTH:g} cm" in got["rule"]
    assert f"mean_near_bed_u_x{100 * h.REACH[0]:g}_{100 * h.REACH[1]:g}cm_m_per_s" in got


def test_crests_of_a_wave_train_are_found_where_they_stand():
    wavelength, start = 0.2, 0.1
    crests = h.surface_crests(X, surface(amplitude=0.006, wavelength=wavelength, start=start), P)
    expected = start + wavelength * (0.25 + np.arange(5))  # the crests between start and station_x
    assert len(crests) == len(expected)
    np.testing.assert_allclose(crests, expected, atol=h.BIN)


def test_waves_lower_than_the_prominence_and_a_flat_surface_have_no_crest():
    assert h.surface_crests(X, surface(amplitude=0.4 * h.CREST_PROMINENCE), P) == []
    assert h.surface_crests(X, surface(), P) == []
    dry = surface()
    dry[:] = np.nan
    assert h.surface_crests(X, dry, P) == []


def test_supercritical_flow_through_the_station_is_a_free_overfall():
    shallow = surface(depth=0.03)  # Froude 0.04 / (0.03 sqrt(9.81 0.03)) = 2.5
    got = h.classify(P, Q, X, shallow, XC, YC, field(bed_u=1.0, top_u=1.2, depth=0.03))
    assert got["verdict"] == "free overfall"
    assert got["froude_at_station"] == pytest.approx(Q / (0.03 * np.sqrt(9.81 * 0.03)))


def test_supercritical_flow_below_the_nappe_only_is_a_jump_below_it():
    eta = surface()
    eta[(X > 0.2) & (X < 0.4)] = 0.03  # a thin fast stream, then the jump up to the tailwater
    got = h.classify(P, Q, X, eta, XC, YC, field(bed_u=0.5, top_u=-0.1))
    assert got["verdict"] == "jump below the nappe"
    assert got["froude_at_station"] < 1 < got["max_froude_x15_100cm"]
    assert 20 <= got["max_froude_x_cm"] <= 40


def test_deep_subcritical_flow_is_judged_by_its_layers_not_its_froude_number():
    got = h.classify(P, Q, X, surface(depth=0.10), XC, YC, field(bed_u=0.5, top_u=0.0, depth=0.10))
    assert got["verdict"] == "plunging jet" and got["max_froude_x15_100cm"] < 1


def test_windows_name_the_run_by_the_fraction_of_time_in_each_state():
    waves = {"surface_crest_count": 3}
    got = h.verdict_over_windows(["undular jump"] * 7 + ["transitional"] * 3, waves)
    assert got["verdict"] == "undular jump" and got["window_fractions"]["undular jump"] == pytest.approx(0.7)
    assert got["windows"] == 10 and got["state_changes"] == 1
    # the same windows without a wave train on the averaged surface
    assert h.verdict_over_windows(["undular jump"] * 7 + ["transitional"] * 3,
                                  {"surface_crest_count": 1})["verdict"] == "surface jet without a wave train"
    # below the fraction: both states present is oscillating, else mixed
    swing = ["plunging jet", "plunging jet", "undular jump", "undular jump", "transitional"] * 2
    assert h.verdict_over_windows(swing, waves)["verdict"] == "oscillating"
    assert h.verdict_over_windows(["plunging jet"] * 5 + ["transitional"] * 5, waves)["verdict"] == "mixed"
    assert h.verdict_over_windows(["plunging jet"] * 6 + ["undular jump"] * 4, waves)["verdict"] == "plunging jet"
    assert h.verdict_over_windows([], {"verdict": "transitional"})["verdict"] == "transitional"


def test_the_window_rule_text_follows_its_constants():
    got = h.verdict_over_windows(["plunging jet"], {})
    assert f">= {h.VERDICT_FRACTION:g}" in got["window_rule"] and f"{h.WINDOW:g} s windows" in got["window_rule"]
    assert set(got["window_fractions"]) == set(h.STATES)
    assert {h.verdict_over_windows(w, {"surface_crest_count": 0})["verdict"] for w in (
        ["undular jump"] * 3, ["plunging jet", "undular jump"], ["transitional", "plunging jet", "free overfall"])} <= set(
        h.VERDICTS)
