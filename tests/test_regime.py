"""The regime rule (tmps.hydraulics.classify) and the crest finder (surface_crests) on synthetic
time-averaged fields: a jet on the bed, a jet on the surface over reversed bed flow with a wave
train, and flows that are neither."""
from types import SimpleNamespace

import numpy as np
import pytest

from tmps import hydraulics as h

P = SimpleNamespace(v_in=0.8, station_x=1.0)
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
    got = h.classify(P, X, surface(), XC, YC, u)
    assert got["verdict"] == "plunging jet"
    assert got["mean_near_bed_u_x10_50cm_m_per_s"] == pytest.approx(
        np.mean(np.where((XC[(XC >= 0.1) & (XC <= 0.5)] > 0.15) & (XC[(XC >= 0.1) & (XC <= 0.5)] < 0.25), 0.6,
                         np.where(XC[(XC >= 0.1) & (XC <= 0.5)] > 0.4, 0.3, 0.5))))
    assert 15 <= got["jet_meets_bed_x_cm"] <= 25
    assert got["min_upper_layer_u_x15_35cm_m_per_s"] == pytest.approx(-0.15)
    assert got["surface_crest_count"] == 0


def test_a_surface_jet_over_reversed_bed_flow_with_waves_is_undular():
    got = h.classify(P, X, surface(amplitude=0.01), XC, YC, field(bed_u=-0.1, top_u=0.4))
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
    assert h.classify(P, X, surface(), XC, YC, field(bed_u, top_u))["verdict"] == "transitional", why


def test_the_rule_text_and_keys_follow_the_constants():
    got = h.classify(P, X, surface(), XC, YC, field(0.5, 0.0))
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
