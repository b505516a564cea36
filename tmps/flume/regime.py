"""The flow regime below the drop, a post-process of what a flume run measured (tmps.flume.monitor).

``classify`` names the state of one time-averaged field (a whole averaging window, or one short
window of it); ``verdict_over_windows`` names the run from the states of its short windows.

States, from the lowest tailwater to the highest:

- ``free overfall``: the flow is supercritical (Froude number q / (h sqrt(g h)) above
  SUPERCRITICAL_FROUDE) at the station: the jump has been swept past it, downstream.
- ``jump below the nappe``: supercritical somewhere over SUPERCRITICAL_REACH below the nappe's
  impact, subcritical at the station: a hydraulic jump stands between them.
- ``plunging jet``: the main flow runs along the bed (near-bed u > JET_SPEED v_in and faster than
  the upper layer by MARGIN v_in over REACH).
- ``undular jump``: the main flow rides the surface by the same measures, with reverse flow on the
  bed over REVERSE_BED_REACH (a surface flow).
- ``transitional``: none of these.

Over a run's windows: a state holding VERDICT_FRACTION of them names the run (the undular jump also
needs UNDULAR_CRESTS crests on the time-averaged surface, else it is a ``surface jet without a wave
train``); else ``oscillating`` when plunging and undular windows each hold OSCILLATING_FRACTION;
else ``mixed``.
"""
import math

import numpy as np

BIN = 0.01  # profile bins and velocity cells of the measured fields [m]

# The rule's numbers, used by the rule, the summary's keys and its text alike.
REACH = (0.10, 0.50)  # where the layers are compared [m from the step face]
NEAR_BED_DEPTH = 0.02  # the near-bed layer: the lowest this many metres
UPPER_FRACTION = 1.0 / 3.0  # the upper layer: this top fraction of the depth
JET_SPEED = 0.2  # a layer carries the jet when its mean u exceeds this times v_in
MARGIN = 0.1  # ... and exceeds the other layer's by this times v_in
REVERSE_BED_REACH = (0.25, 0.45)  # where the undular jump reverses the bed flow [m]
VORTEX_REACH = (0.15, 0.35)  # where a plunging jet's vortex reverses the upper flow [m]
ROLLER_REACH = (0.0, 0.10)  # where the roller by the step turns the flow over the depth [m]
ROLLER_SPEED = 0.05  # u must exceed +this and fall below -this in one column there [m/s]
JET_SEARCH = (0.0, 0.6)  # where the near-bed speed peak (the jet meeting the bed) is sought [m]
CREST_PROMINENCE = 0.003  # a surface crest stands at least this above its surroundings [m]
SUPERCRITICAL_FROUDE = 1.0  # the flow is supercritical above this Froude number
SUPERCRITICAL_REACH = (0.15, None)  # where supercritical flow below the nappe is sought [m]; None: the station
WINDOW = 1.0  # the short windows a run's observation is cut into [s]
VERDICT_FRACTION = 0.6  # a state in at least this fraction of the windows names the run
OSCILLATING_FRACTION = 0.2  # plunging and undular windows each at least this fraction: oscillating
UNDULAR_CRESTS = 2  # crests of CREST_PROMINENCE on the time-averaged surface an undular jump shows

STATES = ("free overfall", "jump below the nappe", "plunging jet", "transitional", "undular jump")
VERDICTS = STATES + ("surface jet without a wave train", "oscillating", "mixed")  # a run's, over its windows


def _cm(reach) -> str:
    return f"x{100 * reach[0]:g}_{100 * reach[1]:g}cm"


_UPPER_KEY, _UPPER_NAME = ("upper_third", "top third of the depth") if abs(UPPER_FRACTION - 1.0 / 3.0) < 1e-12 else (
    f"upper_{UPPER_FRACTION:g}", f"top {UPPER_FRACTION:g} of the depth")
# the summary's keys of the layer figures, which tools read back (tmps/tools/regimes.py)
NEAR_BED_U_KEY = f"mean_near_bed_u_{_cm(REACH)}_m_per_s"
UPPER_U_KEY = f"mean_{_UPPER_KEY}_u_{_cm(REACH)}_m_per_s"
MIN_BED_U_KEY = f"min_near_bed_u_{_cm(REVERSE_BED_REACH)}_m_per_s"


def froude(q: float, depth, g: float):
    """q / (h sqrt(g h)) over depths h (NaN where h <= 0)."""
    depth = np.asarray(depth, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(depth > 0, q / (np.maximum(depth, 1e-12) * np.sqrt(g * np.maximum(depth, 1e-12))), np.nan)


def classify(p, q, x, eta, xc, yc, u) -> dict:
    """The state of one time-averaged field, with the numbers behind it.

    ``p``: the flume's parameters (v_in, g, station_x); ``q``: the discharge [m^2/s]; ``x``,
    ``eta``: profile bin centres and surface elevation above the downstream bed (NaN: dry);
    ``xc``, ``yc``: cell centres of the velocity grid, ``u[i, j]`` its x-velocity (NaN where dry).
    """
    v_in = p.v_in
    near_cells = max(1, int(round(NEAR_BED_DEPTH / (yc[1] - yc[0])))) if len(yc) > 1 else 1
    near_bed = np.array([_mean_finite(col[:near_cells]) for col in u])
    depth = np.interp(xc, x, np.nan_to_num(eta, nan=0.0))  # surface elevation over the cell columns
    upper = np.array([_mean_finite(col[(yc > (1.0 - UPPER_FRACTION) * d) & (yc < d)]) for col, d in zip(u, depth)])

    def over(values, reach):
        return values[(xc >= reach[0]) & (xc <= reach[1])]

    bed_flow, top_flow = over(near_bed, REACH), over(upper, REACH)
    bed_u, top_u = _mean_finite(bed_flow), _mean_finite(top_flow)
    jet_on_bed_fraction = float(np.mean(bed_flow > JET_SPEED * v_in)) if len(bed_flow) else 0.0
    surface_jet_fraction = float(np.mean(top_flow > JET_SPEED * v_in)) if len(top_flow) else 0.0
    reverse_above = _min_finite(over(upper, VORTEX_REACH))
    reverse_bed = _min_finite(over(near_bed, REVERSE_BED_REACH))
    near_step = [col for col, xv in zip(u, xc) if ROLLER_REACH[0] <= xv <= ROLLER_REACH[1]]
    roller = bool(any(np.nanmax(c) > ROLLER_SPEED and np.nanmin(c) < -ROLLER_SPEED
                      for c in near_step if np.isfinite(c).any()))
    crests = surface_crests(x, eta, p)
    after = (xc >= JET_SEARCH[0]) & (xc <= JET_SEARCH[1]) & np.isfinite(near_bed)
    jet_x = float(xc[after][np.argmax(near_bed[after])]) if after.any() else None
    flat = eta[(x >= 0.3) & (x <= p.station_x) & np.isfinite(eta)]
    # Froude numbers of the section-mean flow, from the averaged surface (the bed is y = 0 for x > 0)
    h_station = surface_at(x, eta, p.station_x)
    fr_station = float(froude(q, h_station, p.g)) if math.isfinite(h_station) else math.nan
    sup_reach = (SUPERCRITICAL_REACH[0], SUPERCRITICAL_REACH[1] or p.station_x)
    below = (x >= sup_reach[0]) & (x <= sup_reach[1]) & np.isfinite(eta)
    fr_below = froude(q, eta[below], p.g)
    fr_max = float(np.nanmax(fr_below)) if below.any() and np.isfinite(fr_below).any() else math.nan
    x_fr_max = float(x[below][np.nanargmax(fr_below)]) if math.isfinite(fr_max) else None

    margin = MARGIN * v_in
    plunging = bed_u > JET_SPEED * v_in and bed_u > top_u + margin
    undular = top_u > JET_SPEED * v_in and top_u > bed_u + margin and reverse_bed is not None and reverse_bed < 0
    if fr_station > SUPERCRITICAL_FROUDE:
        verdict = "free overfall"
    elif fr_max > SUPERCRITICAL_FROUDE:
        verdict = "jump below the nappe"
    else:
        verdict = "plunging jet" if plunging else "undular jump" if undular else "transitional"
    reach, bed_cm = _cm(REACH), f"{100 * NEAR_BED_DEPTH:g} cm"
    return {
        "verdict": verdict,
        NEAR_BED_U_KEY: bed_u,
        UPPER_U_KEY: top_u,
        f"near_bed_u_above_{JET_SPEED:g}_v_in_fraction_{reach}": jet_on_bed_fraction,
        f"{_UPPER_KEY}_u_above_{JET_SPEED:g}_v_in_fraction_{reach}": surface_jet_fraction,
        f"min_upper_layer_u_{_cm(VORTEX_REACH)}_m_per_s": reverse_above,
        MIN_BED_U_KEY: reverse_bed,
        f"roller_{_cm(ROLLER_REACH)}": roller,
        "jet_meets_bed_x_cm": None if jet_x is None else 100 * jet_x,
        "surface_crests_x_cm": [100 * c for c in crests],
        "surface_crest_count": len(crests),
        "surface_range_x30cm_to_station_cm": float(100 * (flat.max() - flat.min())) if len(flat) else None,
        "froude_at_station": fr_station,
        f"max_froude_{_cm(sup_reach)}": fr_max,
        "max_froude_x_cm": None if x_fr_max is None else 100 * x_fr_max,
        "rule": f"Froude q / (h sqrt(g h)) > {SUPERCRITICAL_FROUDE:g} at the station: free overfall; "
                f"> {SUPERCRITICAL_FROUDE:g} at x = {100 * sup_reach[0]:g}-{100 * sup_reach[1]:g} cm only: jump below "
                f"the nappe; else over x = {100 * REACH[0]:g}-{100 * REACH[1]:g} cm, near bed = lowest {bed_cm}, upper = "
                f"{_UPPER_NAME}. plunging: mean near-bed u > {JET_SPEED:g} v_in and above the upper layer's by "
                f"{MARGIN:g} v_in; undular: mean upper u > {JET_SPEED:g} v_in and above the near-bed one by "
                f"{MARGIN:g} v_in, with reverse flow on the bed at x = {100 * REVERSE_BED_REACH[0]:g}-"
                f"{100 * REVERSE_BED_REACH[1]:g} cm; else transitional",
    }


def verdict_over_windows(states, averaged: dict = None) -> dict:
    """The run's verdict from the states of its short windows (``classify``'s verdicts, in time
    order) and the regime of its time-averaged field (``averaged``: its crests count)."""
    n = len(states)
    fractions = {s: (sum(1 for w in states if w == s) / n if n else 0.0) for s in STATES}
    crests = averaged.get("surface_crest_count", 0) if averaged else 0
    leading = max(STATES, key=lambda s: fractions[s])
    if n == 0:
        verdict = averaged["verdict"] if averaged else "no window"
    elif fractions[leading] >= VERDICT_FRACTION:
        verdict = leading
        if leading == "undular jump" and crests < UNDULAR_CRESTS:
            verdict = "surface jet without a wave train"
    elif fractions["plunging jet"] >= OSCILLATING_FRACTION and fractions["undular jump"] >= OSCILLATING_FRACTION:
        verdict = "oscillating"
    else:
        verdict = "mixed"
    switches = sum(1 for a, b in zip(states, states[1:]) if a != b)
    return {"verdict": verdict, "windows": n, "window_s": WINDOW,
            "window_fractions": fractions, "window_states": list(states), "state_changes": switches,
            "averaged_surface_crest_count": crests,
            "window_rule": f"{WINDOW:g} s windows, each classified alone; a state in >= {VERDICT_FRACTION:g} of them "
                           f"names the run (undular also needs >= {UNDULAR_CRESTS} crests of "
                           f"{1000 * CREST_PROMINENCE:g} mm on the averaged surface, else: surface jet without a wave "
                           f"train); else oscillating if plunging and undular each >= {OSCILLATING_FRACTION:g}; else "
                           f"mixed"}


def surface_at(x, eta, x_station, half_width=BIN) -> float:
    """The surface elevation at x_station: the mean over the profile bins within half_width of it (NaN: dry)."""
    return _mean_finite(eta[np.abs(np.asarray(x) - x_station) <= half_width + 1e-9])


def surface_crests(x, eta, p, prominence=CREST_PROMINENCE):
    """Crests of the averaged surface from x = 5 cm to the station: local maxima (of the surface
    smoothed over 3 cm) whose prominence, the height above the higher of the lowest points between
    them and the next higher surface on either side, is at least ``prominence``."""
    sel = (x >= 0.05) & (x <= p.station_x) & np.isfinite(eta)
    xs, es = x[sel], eta[sel]
    if len(es) < 5:
        return []
    smooth = np.convolve(es, np.ones(3) / 3, mode="valid")
    xs = xs[1:-1]
    crests = []
    for k in range(1, len(smooth) - 1):
        if not (smooth[k] >= smooth[k - 1] and smooth[k] > smooth[k + 1]):
            continue
        left = smooth[:k][::-1]
        right = smooth[k + 1:]
        bases = []
        for side in (left, right):
            higher = np.flatnonzero(side > smooth[k])
            stretch = side[: higher[0]] if len(higher) else side
            bases.append(stretch.min())
        if smooth[k] - max(bases) >= prominence:
            crests.append(float(xs[k]))
    return crests


def _min_finite(values):
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(values.min()) if len(values) else None


def _mean_finite(values):
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else math.nan
