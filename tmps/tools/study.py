"""Accuracy against cost: sweep the settings that trade one for the other on problems with known
answers, and write a table and a plot.

    python -m tmps.tools.study [--quick] [--out renders/study] [--problems still_tank,dam_break,channel,flume]
                         [--no-costs]

Knobs: particle spacing l0 (levels each half the last, Δt scaled with l0 so that the acoustic
Courant number c Δt / l0 stays fixed), Δt at the base l0, sound speed c (Δt scaled with 1/c, so the
Mach number changes at a fixed Courant number), precision (f32, f64) and the effects (collision,
time-step guard, pressure smoothing, SPS turbulence, free-slip walls, extrapolated wall pressure,
the second free-surface test). Problems and their error measures are in PROBLEMS. Every point is a
fresh ``python -m tmps`` process, run by a sweep (tmps.tools.sweep) one at a time; its wall time,
particle-steps per second and peak memory come from its summary.json. ``--quick`` runs a few coarse
points in a few minutes (tests/test_study.py). Where a problem's reference is an experiment or its
error does not fall with l0 (Problem.self_measure: the still tank, the dam break), each coarser l0
level is also measured against the finest l0 run (the discretisation error without the model's),
with its order; the plot draws it beside the error against the reference.
Writes OUT/accuracy_cost.md, OUT/accuracy_cost.png, OUT/study.json and each run under
OUT/runs/<problem>/points/<point>/.
"""
import argparse
from dataclasses import asdict, dataclass, field
import json
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

from tmps.output.files import save_figure, write_json, write_text
from tmps.scene import SCENES_DIR
from tmps.tools.sweep import folder_name, sweep


@dataclass(frozen=True)
class Problem:
    name: str
    title: str
    scene: str
    base: tuple  # --set values every point of the problem has
    l0: float  # the base spacing of the knob sweeps
    dt: float  # the time step at the base spacing
    c: float
    nu: float
    levels: tuple  # l0 levels of the full study
    quick_levels: tuple
    error_measure: str
    knobs: bool = True  # sweep dt, c, precision and effects at the base spacing
    also: tuple = ()  # (probe figure, its name, format): a second measure the table shows beside the error
    reference: str = "the reference"  # what the error compares with, in words
    axis: str = "error"  # the plot's y axis: what the error compares, with what, over which times
    # the same measure of each coarser l0 level with the finest l0 run in place of the reference (where the
    # reference is an experiment, or the error against it does not fall with l0): (what it compares, in
    # words; its short form for the plot), or () for none
    self_measure: tuple = ()

    def dt_for(self, l0: float, c: float = None) -> float:
        """Δt at a fixed acoustic Courant number, and within 0.1 l0^2 / nu (the viscous limit)."""
        dt = self.dt * (l0 / self.l0) * (self.c / (c or self.c))
        return min(dt, 0.1 * l0 * l0 / self.nu) if self.nu > 0 else dt


PROBLEMS = {
    "still_tank": Problem(
        "still_tank", "Still tank, 0.1 m deep", "hydrostatic.py",
        ("depth=0.1", "width=0.1", "wall_height=0.15", "t_end=0.5"), 0.005, 1e-4, 15.0, 0.0,
        (0.01, 0.005, 0.0025, 0.00125), (0.02, 0.01, 0.005),
        "RMS over pairs of layers, 2 l0 deep (middle half of the tank, t from 0.25 to 0.5 s), of (P - rho g (H - z)) / "
        "(rho g H); the alternation of single layers next to the wall is the next column",
        also=("profile_rms_rel_error", "RMS over single layers (l0)", ".4f"),
        reference="rho g (H - z)",
        axis="RMS of (P − ρg(H − z)) / ρgH over pairs of layers 2 l0 deep,\nmiddle half of the tank, 0.25 s ≤ t ≤ 0.5 s",
        self_measure=("the same RMS over the coarser run's pairs of layers of (P - P_finest) / (rho g H), P_finest the "
                      "finest run's mean pressure over the same 2 l0 band (the mean of its layers there, pressure.csv)",
                      "(P − P_finest) / ρgH")),
    "dam_break": Problem(
        "dam_break", "Dam-break surge front", "dam_break.py", ("t_end=0.27",), 0.005, 1e-4, 15.0, 1.301e-6,
        (0.01, 0.005, 0.0025, 0.00125), (0.02, 0.01, 0.005),
        "RMS over the reference points with 0 < T <= 3 of (Z - Z_exp) / Z_exp, Koshizuka & Oka (1996)",
        also=("front_max_abs_rel_error", "largest relative error", ".4f"),
        reference="the experiment",
        axis="RMS of (Z − Z_exp) / Z_exp at the experiment's times 0 < T ≤ 3,\nexperiment of Koshizuka & Oka (1996)",
        self_measure=("the same RMS over the experiment's times with 0 < T <= 3 of (Z - Z_finest) / Z_finest, Z_finest "
                      "the finest run's front interpolated at the same T (front.csv)", "(Z − Z_finest) / Z_finest")),
    "channel": Problem(
        "channel", "Poiseuille start-up flow (eq. 4)", "poiseuille.py", (), 5e-4, 1e-4, 0.5, 1e-4,
        (1e-3, 5e-4, 2.5e-4, 1.25e-4), (1e-3, 5e-4, 2.5e-4),
        "RMS over layers and 50 samples in 0 < t <= 0.5 s of (u - u_series) / u_centre, u_centre = g_x H^2 / (8 nu)",
        also=("channel_final_error", "error at t = 0.5 s", ".4f"),
        reference="the series solution",
        axis="RMS of (u − u_series) / u_centre over layers\nand 50 samples in 0 < t ≤ 0.5 s"),
    "flume": Problem(
        "flume", "Drop flume, fixed weir", "plunging.py",
        ("h_out=none", "h_weir=0.0364", "h_init=0.108", "steady_window=2.0", "t_end=20"),
        0.00625, 1.25e-4, 15.0, 1.301e-6, (0.0125, 0.00625, 0.003125), (0.025, 0.0125),
        "the largest of |f - f_ref| / |f_ref| over the tailwater depth at x = 1 m and the x where the jet meets "
        "the bed (f_ref: the Richardson extrapolation of the three levels where their differences shrink at an "
        "observed order p in [0.5, 4], else the finest level) and the outflow over the weir (f_ref = q_in, the discharge balance), all averaged over "
        "2 s of steady flow", knobs=False,
        axis="|f − f_ref| / |f_ref|, averaged over 2 s of steady flow\n(f_ref: Richardson extrapolation or finest level; q_in)"),
}
# (summary key, name, key of its exact value or None: then the trend from coarse to fine is the reference)
FLUME_QUANTITIES = (("h_out_m", "tailwater depth at x = 1 m [m]", None),
                    ("jet_meets_bed_x_cm", "x where the jet meets the bed [cm]", None),
                    ("q_out_m2s", "outflow over the weir [m^2/s]", "q_in_m2s"))


@dataclass
class Point:
    problem: str
    knob: str
    label: str
    sets: tuple
    fp64: bool = False
    result: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        return folder_name("_".join(s.replace("=", "-") for s in self.sets) + ("_f64" if self.fp64 else ""))


def mm(l0: float) -> str:
    return f"{1e3 * l0:g} mm"


def plan(problems, quick: bool) -> list:
    points = []
    for name in problems:
        pr = PROBLEMS[name]
        levels = pr.quick_levels if quick else pr.levels
        for l0 in levels:
            points.append(Point(name, "l0", f"l0 = {mm(l0)}", (f"l0={l0}", f"dt={pr.dt_for(l0):.6g}")))
        if not pr.knobs or (quick and name != "dam_break"):
            continue
        base = (f"l0={pr.l0}",)
        dt_factors = (0.5,) if quick else (2.0, 0.5, 0.25)
        for f in dt_factors:
            points.append(Point(name, "dt", f"dt = {pr.dt * f:g} s", base + (f"dt={pr.dt * f:.6g}",)))
        for f in ((2.0,) if quick else (0.5, 2.0)):
            c = pr.c * f
            points.append(Point(name, "c", f"c = {c:g} m/s", base + (f"c={c:g}", f"dt={pr.dt_for(pr.l0, c):.6g}")))
        points.append(Point(name, "precision", "f64", base + (f"dt={pr.dt:g}",), fp64=True))
        points.append(Point(name, "effects", "collision", base + (f"dt={pr.dt:g}", "collision=true")))
        if not quick:
            points.append(Point(name, "effects", "time-step guard",
                                base + (f"dt={pr.dt:g}", "time_step_guard=adapt")))
            points.append(Point(name, "effects", "pressure smoothing",
                                base + (f"dt={pr.dt:g}", "pressure_smoothing=true")))
            points.append(Point(name, "effects", "turbulence (SPS)",
                                base + (f"dt={pr.dt:g}", "viscosity=true", "turbulence=true")))
            points.append(Point(name, "effects", "free-slip walls",
                                base + (f"dt={pr.dt:g}", "viscosity=true", "free_slip=true")))
            points.append(Point(name, "effects", "extrapolated wall pressure",
                                base + (f"dt={pr.dt:g}", "extrapolated_wall_pressure=true")))
            points.append(Point(name, "effects", "second free-surface test",
                                base + (f"dt={pr.dt:g}", "surface_test=true")))
    return points


def error_of(problem: str, summary: dict):
    """The problem's error measure from a run's summary (None where the run did not finish)."""
    if not summary.get("status", "").startswith("finished"):
        return None
    probes = summary["probes"]
    if problem == "still_tank":
        return probes.get("profile_rms_rel_error_2l0")
    if problem == "dam_break":
        sim, ref = compared_front(probes)
        return float(np.sqrt(np.mean(((sim - ref) / ref) ** 2))) if len(ref) else None
    if problem == "channel":
        return probes.get("channel_rms_error")
    return None  # the flume's errors need all its levels: flume_errors


def compared_front(probes: dict):
    """The dam-break front, simulated and measured, at the experiment's points with 0 < T <= 3."""
    T, ref, sim = (np.array(probes.get(k, [])) for k in ("front_reference_T", "front_reference_Z", "front_simulated_Z"))
    keep = (T > 0) & (T <= 3.0)
    return sim[keep], ref[keep]


def flume_value(summary: dict, key: str):
    if not summary.get("status", "").startswith("finished"):
        return None
    probes = summary["probes"]
    if not probes.get("steady", probes.get("averaged")):  # averaged over the run's last window only (older
        # summaries, written only once steady, have no "steady" key)
        return None
    value = probes.get("regime", {}).get(key) if key == "jet_meets_bed_x_cm" else probes.get(key)
    return float(value) if value is not None else None


def richardson(values):
    """Extrapolated value and observed order p from three levels each half the last, where the
    differences shrink with one sign at an order 0.5 <= p <= 4 (a smaller p makes the
    extrapolation run far past the data); else the finest value, and p where it is defined."""
    f1, f2, f3 = values[-3:]
    d1, d2 = f1 - f2, f2 - f3
    if not (d1 * d2 > 0 and abs(d2) < abs(d1)):
        return f3, None, False
    order = math.log2(d1 / d2)
    if not 0.5 <= order <= 4.0:
        return f3, order, False
    return f3 - d2 / (2**order - 1), order, True


def flume_errors(points: list) -> dict:
    """Per quantity: the values by level, the reference (and the observed order) and each level's
    relative error."""
    levels = [p for p in points if p.problem == "flume" and p.knob == "l0"]
    out = {}
    for key, name, exact_key in FLUME_QUANTITIES:
        summaries = [p.result.get("summary", {}) for p in levels]
        values = [flume_value(s, key) for s in summaries]
        entry = {"name": name, "values": values, "reference": None, "reference_kind": None, "order": None,
                 "errors": [None] * len(values)}
        out[key] = entry
        if any(v is None for v in values):
            continue
        if exact_key is not None:
            ref = summaries[-1]["probes"][exact_key]
            entry.update(reference=ref, reference_kind="exact",
                         errors=[abs(v - ref) / abs(ref) for v in values])
            continue
        if len(values) < 2:
            continue
        ref, order, extrapolated = richardson(values) if len(values) >= 3 else (values[-1], None, False)
        errors = [abs(v - ref) / abs(ref) if ref else None for v in values]
        if not extrapolated:
            errors[-1] = None  # the finest level is its own reference
        entry.update(reference=ref, reference_kind="Richardson" if extrapolated else "finest level",
                     order=order, errors=errors)
    return out


def run_points(points: list, out: Path, arch: str, rerun: bool = True, log=print) -> None:
    """Run the points, a sweep (``tmps.tools.sweep``) per problem, one point at a time so that no
    point's wall time is shared with another's; each a fresh ``python -m tmps`` process under
    OUT/runs/<problem>/points/<point>. A failed point stops the study with its error."""
    for name in dict.fromkeys(p.problem for p in points):
        pr = PROBLEMS[name]
        mine = [p for p in points if p.problem == name]
        named = {p.key: {**dict(s.split("=", 1) for s in p.sets), **({"fp64": "true"} if p.fp64 else {})}
                 for p in mine}
        rows = sweep(SCENES_DIR / pr.scene, sets=pr.base, jobs=1, out=out / "runs" / name, arch=arch, points=named,
                     rerun=rerun, log=lambda line: None)
        failed = [r for r in rows if r["status"] == "failed"]
        if failed:
            raise RuntimeError(f"study: {len(failed)} point(s) of {name} failed: "
                               + "; ".join(f"{r.get('error')}" for r in failed))
        for point in mine:
            load_point(point, out)
            err = point.result["error"]
            log(f"  {point.problem:10s} {point.knob:9s} {point.label:18s} error {fmt(err, '.4g'):>8} "
                f"run {point.result['summary']['wall_time_s']:7.1f} s  ({point.result['summary']['status']})")


def load_point(point: Point, out: Path) -> bool:
    """Read a finished point's summary.json and point.json from OUT/runs; False if it has none."""
    run_dir = out / "runs" / point.problem / "points" / point.key
    if not ((run_dir / "summary.json").exists() and (run_dir / "point.json").exists()):
        return False
    summary = json.loads((run_dir / "summary.json").read_text())
    point.result = {"summary": summary, **json.loads((run_dir / "point.json").read_text()),
                    "error": error_of(point.problem, summary), "run_dir": str(run_dir)}
    return True


def convergence_order(l0s, errors):
    """Least-squares slope of log(error) against log(l0), and the order between successive levels."""
    pairs = [(h, e) for h, e in zip(l0s, errors) if e is not None and e > 0]
    if len(pairs) < 2:
        return None, []
    h, e = np.log([p[0] for p in pairs]), np.log([p[1] for p in pairs])
    slope = float(np.polyfit(h, e, 1)[0])
    steps = [float((e[k] - e[k + 1]) / (h[k] - h[k + 1])) for k in range(len(h) - 1)]
    return slope, steps


def cost_of_a_digit(walls, errors):
    """k in wall time ~ error^-k (least squares along the l0 levels), or None."""
    pairs = [(w, e) for w, e in zip(walls, errors) if e is not None and e > 0 and w > 0]
    if len(pairs) < 2:
        return None
    slope = float(np.polyfit(np.log([p[1] for p in pairs]), np.log([p[0] for p in pairs]), 1)[0])
    return -slope if slope < 0 else None


def cheapest(rows, margin=0.01):
    """The rows no faster row matches in error (the cheapest setting for each error level); an error
    counts as lower only if it is lower by ``margin`` (relative), so round-off does not earn a star."""
    ok = [r for r in rows if r["error"] is not None]
    front = []
    for r in sorted(ok, key=lambda r: (r["wall_s"], r["error"])):
        if not front or r["error"] < (1.0 - margin) * front[-1]["error"]:
            front.append(r)
    return front


def rows_of(points: list):
    """Table rows by problem (the point's settings, error and costs; an l0 level's error against the
    finest l0 run where the problem has a self_measure), the flume's errors and the self-convergence."""
    flume = flume_errors(points) if any(p.problem == "flume" for p in points) else {}
    selfconv = self_convergence(points)
    by_problem = {}
    flume_index = 0
    for p in points:
        s = p.result["summary"]
        fluid = s["particles_initial"]["fluid"]
        row = {"problem": p.problem, "knob": p.knob, "label": p.label, "fp64": p.fp64, "sets": list(p.sets),
               "error": p.result["error"], "wall_s": s["wall_time_s"], "process_s": p.result["process_s"],
               "particle_steps_per_s": s["particle_steps_per_s"], "ns_per_particle_step": s["ns_per_particle_step"],
               "peak_memory_MiB": s.get("peak_memory_MiB"), "fluid_particles": fluid, "steps": s["steps"],
               "simulated_s": s["simulated_time_s"], "status": s["status"],
               "l0": point_l0(p)}
        also = PROBLEMS[p.problem].also
        row["also"] = s["probes"].get(also[0]) if also and s["status"].startswith("finished") else None
        if p.problem in selfconv and p.knob == "l0":
            sc = selfconv[p.problem]
            row["vs_finest"] = sc["vs_finest"][sc["labels"].index(p.label)]
        if p.problem == "dam_break":
            row["front_Z"] = s["probes"].get("front_simulated_Z")
            row["front_compared"] = [values.tolist() for values in compared_front(s["probes"])]  # Z, Z_exp
        if p.problem == "flume":
            row["flume"] = {k: {"value": q["values"][flume_index], "error": q["errors"][flume_index]}
                            for k, q in flume.items()}
            errors = [q["errors"][flume_index] for q in flume.values()]
            # a level that is its own reference for a quantity has no comparable error
            row["error"] = max(errors) if all(e is not None for e in errors) else None
            flume_index += 1
        by_problem.setdefault(p.problem, []).append(row)
    return by_problem, flume, selfconv


def _csv_columns(path: Path, n: int):
    """The first ``n`` columns of a probe's CSV (header skipped), or None where there is no file."""
    if not path.exists():
        return None
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return tuple(data[:, k] for k in range(n))


def layer_profile(point: Point):
    """A still-tank run's mean pressure in layers of one l0 (pressure.csv): layer centres, pressures."""
    return _csv_columns(Path(point.result["run_dir"]) / "pressure.csv", 2)


def front_series(point: Point):
    """A dam-break run's front Z(T): every sample (front.csv), else the summary's Z at the reference times."""
    series = _csv_columns(Path(point.result["run_dir"]) / "front.csv", 2)
    if series is None:
        probes = point.result["summary"]["probes"]
        series = tuple(np.array(probes.get(k, [])) for k in ("front_reference_T", "front_simulated_Z"))
    return series


def point_l0(point: Point) -> float:
    return float(dict(s.split("=", 1) for s in point.sets)["l0"])


def difference(problem: str, run: Point, finer: Point):
    """The problem's error measure of ``run`` with the run ``finer`` in place of the reference (None where
    either did not finish or the measure is not defined for the problem)."""
    if run.result.get("error") is None or finer.result.get("error") is None:
        return None
    if problem == "still_tank":
        coarse, fine = layer_profile(run), layer_profile(finer)
        if coarse is None or fine is None:
            return None
        (_, p), (z_f, p_f), l0 = coarse, fine, point_l0(run)
        pairs = len(p) // 2
        p_pairs = p[:2 * pairs].reshape(-1, 2).mean(axis=1)  # the measure's pairs of layers, 2 l0 deep from the bed
        band = np.floor(z_f / (2 * l0) + 1e-9).astype(int)  # the finest run's layers in each pair's band
        p_fine = np.array([np.nanmean(p_f[band == k]) if np.isfinite(p_f[band == k]).any() else np.nan
                           for k in range(pairs)])
        scale = run.result["summary"]["probes"]["bed_pressure_exact_Pa"]  # rho g H
        rel = (p_pairs - p_fine) / scale
        return float(np.sqrt(np.nanmean(rel**2))) if np.isfinite(rel).any() else None
    if problem == "dam_break":
        probes = run.result["summary"]["probes"]
        T = np.array(probes.get("front_reference_T", []))
        Z = np.array(probes.get("front_simulated_Z", []))
        T_f, Z_f = front_series(finer)
        keep = (T > 0) & (T <= 3.0) & (T <= (T_f[-1] if len(T_f) else -1))
        if not keep.any():
            return None
        z_fine = np.interp(T[keep], T_f, Z_f)
        return float(np.sqrt(np.mean(((Z[keep] - z_fine) / z_fine) ** 2)))
    return None


def self_convergence(points: list) -> dict:
    """Per problem with a ``self_measure``: each coarser l0 level's error against the finest l0 run (the
    discretisation error without the model's), the change between successive levels, and their orders."""
    out = {}
    for name in dict.fromkeys(p.problem for p in points):
        pr = PROBLEMS[name]
        levels = sorted((p for p in points if p.problem == name and p.knob == "l0"), key=point_l0, reverse=True)
        if not pr.self_measure or len(levels) < 2:
            continue
        finest = levels[-1]
        vs_finest = [difference(name, p, finest) for p in levels[:-1]] + [None]
        changes = [difference(name, a, b) for a, b in zip(levels, levels[1:])]
        l0s = [point_l0(p) for p in levels]
        slope, steps = convergence_order(l0s[:-1], vs_finest[:-1])
        # the change from a level to the next finer one estimates the coarser level's own discretisation
        # error (C h^p (1 - 2^-p)) without the finest run's error in it, which steepens the slope above
        change_order, change_steps = convergence_order(l0s[:-1], changes)
        walls = [p.result["summary"]["wall_time_s"] for p in levels]
        out[name] = {"finest_l0": l0s[-1], "finest_label": finest.label, "labels": [p.label for p in levels],
                     "l0": l0s, "wall_s": walls, "vs_finest": vs_finest, "changes": changes, "order": slope,
                     "steps": steps, "change_order": change_order, "change_steps": change_steps,
                     "digit_cost_exponent": cost_of_a_digit(walls[:-1], changes)}
    return out


def fmt(value, spec=".3g"):
    return "—" if value is None else format(value, spec)


def self_convergence_text(name: str, sc: dict, levels: list, reference_falls: bool) -> list:
    """The markdown of a problem's discretisation error: its l0 levels against the finest run."""
    pr = PROBLEMS[name]
    finest = mm(sc["finest_l0"])
    lines = ["", f"### Discretisation error: each l0 level against the finest run (l0 = {finest})", "",
             f"Against the finest run: {pr.self_measure[0]}. It measures the discretisation error alone: what the "
             "method misses at every spacing (the model's error) the runs share, and it cancels.", "",
             f"| l0 | wall [s] | error against {pr.reference} | against the finest run ({finest}) | "
             "change from the next coarser level |", "| --- | --- | --- | --- | --- |"]
    by_label = {r["label"]: r for r in levels}
    for k, label in enumerate(sc["labels"]):
        r = by_label[label]
        vs = "— (the finest run)" if k == len(sc["labels"]) - 1 else fmt(sc["vs_finest"][k], ".4f")
        change = fmt(sc["changes"][k - 1], ".4f") if k else "—"
        lines.append(f"| {mm(sc['l0'][k])} | {r['wall_s']:.1f} | {fmt(r['error'], '.4f')} | {vs} | {change} |")
    steps = ", ".join(f"{x:.2f}" for x in sc["steps"]) or "—"
    change_steps = ", ".join(f"{x:.2f}" for x in sc["change_steps"]) or "—"
    lines += ["", f"Convergence order of the error against the finest run (least-squares slope of log error against "
                  f"log l0 over the coarser levels): **{fmt(sc['order'], '.2f')}**; between successive levels: {steps}. "
                  f"Order of the change between successive levels (it estimates the coarser level's own discretisation "
                  f"error, without the finest run's error, which steepens the slope against the finest run): "
                  f"**{fmt(sc['change_order'], '.2f')}**; between successive pairs: {change_steps}."]
    vs = [v for v in sc["vs_finest"][:-1] if v is not None]
    changes = [c for c in sc["changes"] if c is not None]
    falls = (len(vs) == len(sc["vs_finest"]) - 1 and len(vs) >= 1 and all(np.diff(vs) < 0)
             and len(changes) == len(sc["changes"]) and all(np.diff(changes) < 0)
             and (sc["order"] or 0) > 0.3 and (sc["change_order"] is None or sc["change_order"] > 0.3))
    errors = [r["error"] for r in (by_label[label] for label in sc["labels"])]
    what = "a front" if name == "dam_break" else "a profile"
    listed = ", ".join(fmt(e, ".3f") for e in errors)
    if falls:
        text = (f"**The discretisation error falls with l0** (self-convergence): against the finest run it goes from "
                f"{vs[0]:.3f} at {sc['labels'][0].replace('l0 = ', '')} to {vs[-1]:.3f} at "
                f"{sc['labels'][-2].replace('l0 = ', '')}.")
        k = sc["digit_cost_exponent"]
        if k is not None and k >= 0.3:
            text += (f" Along l0 the wall time grows as (discretisation error)^-{k:.2f}: ten times less of it costs "
                     f"{10**k:.0f} times the wall time.")
        if not reference_falls:
            text += (f" The error against {pr.reference} does not fall with it ({listed} from the coarsest level to "
                     f"the finest): the runs converge, to {what} that differs from {pr.reference}. What stays is the "
                     "method's error, not the resolution's: a finer l0 buys digits of the converged solution, none of "
                     f"agreement with {pr.reference}.")
        else:
            text += f" The error against {pr.reference} falls with it ({listed} from the coarsest level to the finest)."
    else:
        text = (f"**Against the finest run the error does not fall steadily with l0** "
                f"({', '.join(fmt(v, '.3f') for v in sc['vs_finest'][:-1])} from the coarsest level on)")
        last, reference_last = sc["changes"][-1], errors[-1]
        if last and reference_last and last < 0.5 * reference_last:
            a, b = (label.replace("l0 = ", "") for label in sc["labels"][-2:])
            text += (f"; but the two finest levels, {a} and {b}, agree within {last:.3f}, {reference_last / last:.0f} "
                     f"times closer than the finest comes to {pr.reference} ({reference_last:.3f}). The runs settle "
                     f"there on {what} that differs from {pr.reference}: what stays against it is the method's "
                     "error, not the resolution's, and the scatter of the coarser levels is the discretisation's.")
        else:
            text += (": at these spacings the runs have not settled, so the study cannot tell the discretisation's "
                     "error from the method's here.")
    return lines + ["", text]


def markdown(by_problem: dict, flume: dict, costs: dict, machine: str, command: str, selfconv: dict = None):
    lines = ["# Accuracy against cost", "", f"Measured with `{command}` on {machine}.",
             "Wall time is the run's stepping loop (kernels compile in its first steps; blow-up checks every "
             "20 steps and the probes included, no video); the process time adds Python and Taichi start-up. "
             "Particle-steps count fluid particles at the start times steps. Points marked ★ are the cheapest "
             "setting for their error: no other point of the problem is both faster and more accurate.", ""]
    orders = {}
    selfconv = selfconv or {}
    for name, rows in by_problem.items():
        pr = PROBLEMS[name]
        front = {id(r) for r in cheapest(rows)}
        also = f" {pr.also[1]} |" if pr.also else ""
        lines += [f"## {pr.title} (`scenes/{pr.scene}`)", "", f"Error: {pr.error_measure}.", "",
                  f"| knob | setting | error |{also} wall [s] | process [s] | particle-steps/s | ns/particle-step | "
                  "peak memory [MiB] | fluid particles | steps | status |",
                  "| --- " * (11 + bool(pr.also)) + "|"]
        for r in rows:
            star = " ★" if id(r) in front else ""
            status = "finished" if r["status"].startswith("finished") else r["status"]
            also_value = f" {fmt(r['also'], pr.also[2])} |" if pr.also else ""
            lines.append(f"| {r['knob']} | {r['label']} | {fmt(r['error'], '.4f')}{star} |{also_value} {r['wall_s']:.1f} | "
                         f"{r['process_s']:.1f} | {fmt(r['particle_steps_per_s'], '.3g')} | "
                         f"{fmt(r['ns_per_particle_step'], '.0f')} | {fmt(r['peak_memory_MiB'], '.0f')} | "
                         f"{r['fluid_particles']} | {r['steps']} | {status} |")
        levels = [r for r in rows if r["knob"] == "l0"]
        if name == "flume":
            lines += ["", "| quantity | " + " | ".join(r["label"] for r in levels) + " | reference | observed order |",
                      "| --- | " + " | ".join("---" for _ in levels) + " | --- | --- |"]
            for key, q in flume.items():
                vals = " | ".join(f"{fmt(v, '.5g')} ({fmt(None if e is None else 100 * e, '.2f')}%)"
                                  for v, e in zip(q["values"], q["errors"]))
                lines.append(f"| {q['name']} | {vals} | {fmt(q['reference'], '.5g')} ({q['reference_kind'] or '—'}) | "
                             f"{fmt(q['order'], '.2f')} |")
                orders[f"flume {q['name']}"] = q["order"]
        else:
            slope, steps = convergence_order([r["l0"] for r in levels], [r["error"] for r in levels])
            orders[name] = slope
            lines += ["", f"Convergence order in l0 (least-squares slope of log error against log l0): "
                          f"**{fmt(slope, '.2f')}**; between successive levels: "
                          f"{', '.join(f'{s:.2f}' for s in steps) or '—'}."]
            k = cost_of_a_digit([r["wall_s"] for r in levels], [r["error"] for r in levels])
            reference_falls = slope is not None and slope > 0.3
            if reference_falls and k is not None and k >= 0.3:
                lines += ["", f"Cost of a digit along l0: wall time grows as error^-{k:.2f}, so ten times less "
                              f"error costs {10**k:.0f} times the wall time."]
            elif reference_falls:
                lines += ["", "The error falls along l0, but at these sizes the wall time does not grow steadily with "
                              "it, so the cost of a digit is not measured here."]
            else:
                lines += ["", f"Along l0 the error against {pr.reference} does not fall steadily here, so there is "
                              f"no digit of agreement with {pr.reference} to buy with l0"
                              + (" (whether the discretisation converges: below)." if name in selfconv else ".")]
            sc = selfconv.get(name)
            if sc:
                lines += self_convergence_text(name, sc, levels, reference_falls)
                orders[f"{name} against the finest run"] = sc["order"]
                orders[f"{name} change between levels"] = sc["change_order"]
        lines.append("")
    if costs:
        from tmps.tools.effect_costs import table

        lines += ["## The cost of each effect", "", "Measured with `python -m tmps.tools.effect_costs "
                  f"--l0 {costs['l0']} --steps {costs['steps_timed']} --rounds {costs['rounds']}` "
                  "(the study runs it).", "", table(costs), ""]
    return "\n".join(lines), orders


# the plot's colour and marker per knob, and a marker per effect (all in the effects' colour)
KNOB_STYLE = {"l0": ("tab:blue", "o"), "dt": ("tab:orange", "s"), "c": ("tab:green", "^"),
              "precision": ("tab:red", "D"), "effects": ("tab:purple", "v")}
EFFECT_MARKERS = {"collision": "v", "time-step guard": "<", "pressure smoothing": ">", "turbulence (SPS)": "P",
                  "free-slip walls": "X", "extrapolated wall pressure": "p", "second free-surface test": "d"}
SELF_LEGEND = "l0: each level against the finest l0 run (the same measure, its values in place of the reference)"
FRONT_LEGEND = "cheapest for its error (★ in the table): no point is both faster and more accurate"
KNOB_LEGEND = {"l0": "l0: levels each half the last (Δt ∝ l0), against the reference",
               "dt": "Δt changed at the base l0", "c": "c changed at the base l0 (Δt ∝ 1/c)",
               "precision": "f64 at the base l0"}


def place_labels(ax, items, renderer) -> None:
    """Annotate ``items`` ((x, y, text, colour), most important first) near their points: each at the
    first of a ring of offsets (nearest first; further out with a leader line) where it overlaps no
    earlier label or leader line, no plotted marker and no drawn line, and stays inside the axes; where
    no offset is free, at the one that overlaps least."""
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

    inside = ax.get_window_extent(renderer)
    px = renderer.points_to_pixels(1.0)

    def along(a, b):  # points every 2 pt from display point a to b
        n = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) / (2 * px)))
        return np.column_stack([np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n)])

    markers, dots = [], [np.zeros((0, 2))]  # marker boxes; points along the drawn lines (display coordinates)
    for line in ax.get_lines():
        xy = ax.transData.transform(np.column_stack(line.get_data()).astype(float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if line.get_marker() not in (None, "None", "", " "):
            r = (0.5 * line.get_markersize() + 1.5) * px
            markers += [Bbox.from_extents(a - r, b - r, a + r, b + r) for a, b in xy]
        if line.get_linestyle() not in ("None", "", " ") and len(xy) > 1:
            if line.get_drawstyle() == "steps-post":  # the step line's corners
                xy = np.insert(xy, range(1, len(xy)), np.column_stack([xy[1:, 0], xy[:-1, 1]]), axis=0)
            dots += [along(a, b) for a, b in zip(xy[:-1], xy[1:])]
    dots = np.vstack(dots)
    labels = []  # the placed labels' boxes

    def within(points, box) -> int:
        return int(np.count_nonzero((points[:, 0] > box.x0) & (points[:, 0] < box.x1)
                                    & (points[:, 1] > box.y0) & (points[:, 1] < box.y1)))

    def cost(box, leader) -> float:
        """0 where the label and its leader line overlap nothing; else how badly they do."""
        out = 100.0 * (box.x0 < inside.x0 or box.x1 > inside.x1 or box.y0 < inside.y0 or box.y1 > inside.y1)
        hits = 3.0 * sum(box.overlaps(m) for m in markers) + 0.2 * within(dots, box)
        crossed = sum(box.overlaps(b) for b in labels) + sum(within(leader, b) > 0 for b in labels)
        return out + hits + 10.0 * crossed

    offsets = []  # (dx, dy) in points, the text's alignment, with a leader line: nearest first, then by angle
    for radius in (9, 16, 26, 40, 56, 75, 100):
        for k in range(16):
            a = 2 * math.pi * k / 16
            ca, sa = math.cos(a), math.sin(a)
            ha = "left" if ca > 0.3 else "right" if ca < -0.3 else "center"
            va = "bottom" if sa > 0.3 else "top" if sa < -0.3 else "center"
            offsets.append((radius * ca, radius * sa, ha, va, radius > 9))
    for x, y, text, colour in items:
        at = ax.transData.transform((x, y))
        best = None
        for dx, dy, ha, va, leader in offsets:
            ann = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", ha=ha, va=va, fontsize=7,
                              color=colour, annotation_clip=False,
                              arrowprops=dict(arrowstyle="-", lw=0.6, color=colour, shrinkA=1, shrinkB=5)
                              if leader else None)
            ann.update_positions(renderer)
            box = Text.get_window_extent(ann, renderer).expanded(1.06, 1.15)  # the text, without its leader line
            line = along(at, ((box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2))[2:] if leader else np.zeros((0, 2))
            line = line[~((line[:, 0] > box.x0) & (line[:, 0] < box.x1) & (line[:, 1] > box.y0)
                          & (line[:, 1] < box.y1))]  # the leader runs from the point towards the text's centre
            score = cost(box, line)
            if best is None or score < best[0]:
                if best is not None:
                    best[1].remove()
                best = (score, ann, box, line)
            else:
                ann.remove()
            if score == 0:
                break
        _, _, box, line = best
        labels.append(box)
        markers.append(box)
        dots = np.vstack([dots, line])  # later labels keep off this one's leader too


def minor_label(value: float, subs, axis) -> str:
    """A log axis's minor tick as a plain number: at ``subs`` x 10^k, or at every tick where the axis
    spans less than half a decade."""
    low, high = sorted(axis.get_view_interval())
    mantissa = round(value / 10 ** math.floor(math.log10(value) + 1e-9))
    return f"{value:g}" if mantissa in subs or (low > 0 and high / low < 10**0.5) else ""


def plot(by_problem: dict, flume: dict, path: Path, selfconv: dict = None) -> None:
    """Error against wall time, one panel per problem: each point in its knob's colour and marker (the
    flume: one line per quantity along l0), the cheapest setting for each error (★ in the table) as a
    step line, and where the problem has a self_measure its l0 levels against the finest run (open
    markers, dashed). The y axis names what the error compares; only the l0 levels and the cheapest
    points are labelled, each where it overlaps nothing."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.lines import Line2D
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    selfconv = selfconv or {}
    names = list(by_problem)
    columns = min(2, len(names))
    rows_n = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows_n, columns, figsize=(6.6 * columns, 5.3 * rows_n + 1.2), squeeze=False)
    handles, effect_handles = {}, {}  # the figure's two legends: label -> handle
    to_label = {}  # axes -> [(x, y, text, colour)]
    for ax, name in zip(axes.flat, names):
        pr = PROBLEMS[name]
        rows = [r for r in by_problem[name] if r["error"] is not None or r.get("flume")]
        levels = sorted((r for r in rows if r["knob"] == "l0"), key=lambda r: -r["l0"])
        items = []
        front = cheapest(by_problem[name])
        if name == "flume":
            for (key, q), colour in zip(flume.items(), ("tab:blue", "tab:cyan", "tab:olive")):
                pts = [(r["wall_s"], r["flume"][key]["error"]) for r in levels
                       if r["flume"][key]["error"] is not None and r["flume"][key]["error"] > 0]
                if pts:
                    ax.plot(*zip(*pts), "o-", color=colour, ms=4, label=q["name"].split(" [")[0])
            for r in levels:  # each level named once, above its largest error
                errors = [v["error"] for v in r["flume"].values() if v["error"]]
                if errors:
                    items.append((r["wall_s"], max(errors), mm(r["l0"]), "0.2"))
        else:
            for knob, (colour, marker) in KNOB_STYLE.items():
                group = [r for r in rows if r["knob"] == knob and r["error"] is not None]
                if not group:
                    continue
                if knob == "effects":
                    for r in group:
                        h, = ax.plot(r["wall_s"], r["error"], EFFECT_MARKERS.get(r["label"], "8"), color=colour, ms=7,
                                     mec="white", mew=0.4, zorder=3)
                        effect_handles.setdefault(r["label"], h)
                    continue
                style = "-" if knob == "l0" else ""
                h, = ax.plot([r["wall_s"] for r in group], [r["error"] for r in group], marker=marker, ls=style,
                             color=colour, ms=5 if knob == "l0" else 7, mec="white", mew=0.4, zorder=3)
                handles.setdefault(KNOB_LEGEND[knob], h)
            sc = selfconv.get(name)
            if sc:
                pts = [(r["wall_s"], r["vs_finest"]) for r in levels if r.get("vs_finest")]
                if pts:
                    h, = ax.plot(*zip(*pts), "o--", color="tab:blue", mfc="white", ms=5, zorder=3)
                    handles.setdefault(SELF_LEGEND, h)
            for r in levels:
                base = abs(r["l0"] - pr.l0) < 1e-12 and pr.knobs and len(rows) > len(levels)
                y = r["error"] if r["error"] is not None else r.get("vs_finest")
                if y is not None:
                    items.append((r["wall_s"], y, mm(r["l0"]) + (" (base)" if base else ""), "tab:blue"))
        for r in front:  # the cheapest points that are not l0 levels (those are named already)
            if r["knob"] != "l0":
                items.append((r["wall_s"], r["error"], r["label"], KNOB_STYLE.get(r["knob"], ("k",))[0]))
        if front:
            xs, ys = [r["wall_s"] for r in front], [r["error"] for r in front]
            ax.step(xs, ys, where="post", color="k", lw=1.0, alpha=0.75, zorder=2)
            ax.plot(xs, ys, "*", color="k", mfc="none", ms=13, mew=0.9, zorder=4)
            if name == "flume":
                ax.legend(handles=ax.get_lines()[:-2] + [Line2D([], [], color="k", lw=1.0, marker="*", mfc="none",
                                                                 ms=10, label="cheapest for its error (largest of the three)")],
                          fontsize=7, loc="best")
            else:
                handles.setdefault(FRONT_LEGEND, Line2D([], [], color="k", lw=1.0, marker="*", mfc="none", ms=10))
        if not ax.has_data():  # nothing measured to plot (every point failed)
            ax.set_title(pr.title + ": no finished point", fontsize=10)
            continue
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis, subs in ((ax.xaxis, (2, 5)), (ax.yaxis, (2, 3, 5))):  # plain numbers at 1, 2, (3,) 5 x 10^k
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(FuncFormatter(lambda v, _, subs=subs, axis=axis: minor_label(v, subs, axis)))
        ax.tick_params(which="minor", labelsize=7)
        ax.tick_params(which="major", labelsize=8)
        ax.margins(x=0.12, y=0.12)
        ax.set_xlabel("wall time of the run's stepping loop [s]", fontsize=9)
        ylabel = pr.axis
        if selfconv.get(name):
            ylabel += f"\nopen, dashed: {pr.self_measure[1]}, finest run l0 = {mm(selfconv[name]['finest_l0'])}"
        ax.set_ylabel(ylabel, fontsize=8)
        ax.set_title(pr.title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        to_label[ax] = items
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    order = [KNOB_LEGEND["l0"], SELF_LEGEND, FRONT_LEGEND] + [KNOB_LEGEND[k] for k in ("dt", "c", "precision")]
    handles = {label: handles[label] for label in order if label in handles}
    legend_rows = max(len(handles), len(effect_handles) + 1)
    bottom = (0.25 + 0.2 * legend_rows) / fig.get_figheight() if handles or effect_handles else 0
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="lower left", fontsize=8, frameon=False,
                   bbox_to_anchor=(0.04, 0.005))
    if effect_handles:
        fig.legend(list(effect_handles.values()), list(effect_handles), loc="lower left", fontsize=8, frameon=False,
                   bbox_to_anchor=(0.66, 0.005), title="effects, each alone at the base l0", title_fontsize=8,
                   alignment="left")
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax, items in to_label.items():
        ax.set_xlim(ax.get_xlim())
        ax.set_ylim(ax.get_ylim())
        place_labels(ax, items, renderer)
    save_figure(fig, path, dpi=120)


def machine_description() -> str:
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} CPU cores ({cpu}), Python {platform.python_version()}, Taichi CPU backend, f32 unless marked"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.study", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few coarse points (minutes), for the test")
    ap.add_argument("--out", type=Path, default=Path("renders/study"))
    ap.add_argument("--problems", default=",".join(PROBLEMS), help=f"comma-separated, of {', '.join(PROBLEMS)}")
    ap.add_argument("--no-costs", action="store_true", help="skip the effect costs")
    ap.add_argument("--arch", choices=["cpu", "cuda", "vulkan"], default="cpu")
    ap.add_argument("--resume", action="store_true", help="keep the points (and effect costs) already in OUT")
    ap.add_argument("--report", action="store_true",
                    help="run nothing: rebuild the table, plot and record from what OUT holds")
    args = ap.parse_args(argv)
    problems = [p.strip() for p in args.problems.split(",") if p.strip()]
    unknown = [p for p in problems if p not in PROBLEMS]
    if unknown or not problems:
        print(f"tmps.tools.study: error: --problems {args.problems!r}: choose from {', '.join(PROBLEMS)}", file=sys.stderr)
        return 2
    command = "python -m tmps.tools.study" + (" --quick" if args.quick else "") + \
        ("" if problems == list(PROBLEMS) else f" --problems {','.join(problems)}") + (" --no-costs" if args.no_costs else "")
    points = plan(problems, args.quick)
    print(f"tmps.tools.study: {len(points)} runs{'' if args.no_costs else ' and the effect costs'}; results in {args.out}/")
    t0 = time.perf_counter()
    costs_path = args.out / "effect_costs.json"
    todo = [p for p in points if not ((args.report or args.resume) and load_point(p, args.out))]
    if args.report and todo:
        print(f"tmps.tools.study: error: --report: {args.out}/runs has no run of {todo[0].problem} {todo[0].label}",
              file=sys.stderr)
        return 2
    run_points(todo, args.out, args.arch, rerun=not args.resume)
    costs = {}
    if not args.no_costs:
        if (args.report or args.resume) and costs_path.exists():
            costs = json.loads(costs_path.read_text())
        elif args.report:
            print(f"tmps.tools.study: error: --report: {costs_path} is missing (or add --no-costs)", file=sys.stderr)
            return 2
        else:
            from tmps.tools.effect_costs import measure_all

            costs = measure_all(0.01, 300, 20, 1, args.arch) if args.quick else \
                measure_all(0.005, 2000, 100, 3, args.arch)
            write_json(costs_path, costs)
    by_problem, flume, selfconv = rows_of(points)
    text, orders = markdown(by_problem, flume, costs, machine_description(), command, selfconv)
    total = time.perf_counter() - t0
    previous = args.out / "study.json"
    if args.report and previous.exists():
        total = json.loads(previous.read_text()).get("total_s", total)
    text += f"\nThe whole study took {total / 60:.1f} minutes{' (the runs it reports)' if args.report else ''}.\n"
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "accuracy_cost.md", text)
    plot(by_problem, flume, args.out / "accuracy_cost.png", selfconv)
    record = {"command": command, "machine": machine_description(), "total_s": total, "orders": orders,
              "rows": by_problem, "flume": flume, "self_convergence": selfconv, "effect_costs": costs,
              "points": [{k: v for k, v in asdict(p).items() if k != "result"} for p in points]}
    write_json(args.out / "study.json", record)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
