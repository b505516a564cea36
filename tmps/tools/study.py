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
points in a few minutes (tests/test_study.py).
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
        also=("profile_rms_rel_error", "RMS over single layers (l0)", ".4f")),
    "dam_break": Problem(
        "dam_break", "Dam-break surge front", "dam_break.py", ("t_end=0.27",), 0.005, 1e-4, 15.0, 1.301e-6,
        (0.01, 0.005, 0.0025, 0.00125), (0.02, 0.01, 0.005),
        "RMS over the reference points with 0 < T <= 3 of (Z - Z_exp) / Z_exp, Koshizuka & Oka (1996)",
        also=("front_max_abs_rel_error", "largest relative error", ".4f")),
    "channel": Problem(
        "channel", "Poiseuille start-up flow (eq. 4)", "poiseuille.py", (), 5e-4, 1e-4, 0.5, 1e-4,
        (1e-3, 5e-4, 2.5e-4, 1.25e-4), (1e-3, 5e-4, 2.5e-4),
        "RMS over layers and 50 samples in 0 < t <= 0.5 s of (u - u_series) / u_centre, u_centre = g_x H^2 / (8 nu)",
        also=("channel_final_error", "error at t = 0.5 s", ".4f")),
    "flume": Problem(
        "flume", "Drop flume, fixed weir", "plunging.py",
        ("h_out=none", "h_weir=0.0364", "h_init=0.108", "steady_window=2.0", "t_end=20"),
        0.00625, 1.25e-4, 15.0, 1.301e-6, (0.0125, 0.00625, 0.003125), (0.025, 0.0125),
        "the largest of |f - f_ref| / |f_ref| over the tailwater depth at x = 1 m and the x where the jet meets "
        "the bed (f_ref: the Richardson extrapolation of the three levels where their differences shrink at an "
        "observed order p in [0.5, 4], else the finest level) and the outflow over the weir (f_ref = q_in, the discharge balance), all averaged over "
        "2 s of steady flow", knobs=False),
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
                    "error": error_of(point.problem, summary)}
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


def rows_of(points: list) -> dict:
    """Table rows by problem: the point's settings, error and costs."""
    flume = flume_errors(points) if any(p.problem == "flume" for p in points) else {}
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
               "l0": float(dict(x.split("=") for x in p.sets)["l0"])}
        also = PROBLEMS[p.problem].also
        row["also"] = s["probes"].get(also[0]) if also and s["status"].startswith("finished") else None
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
    return by_problem, flume


def front_changes(levels) -> list:
    """RMS relative change of the dam-break front between successive l0 levels (self-convergence)."""
    out = []
    for a, b in zip(levels, levels[1:]):
        (za, ref), (zb, _) = (np.array(level["front_compared"]) for level in (a, b))
        n = min(len(za), len(zb))
        out.append(float(np.sqrt(np.mean(((za[:n] - zb[:n]) / ref[:n]) ** 2))))
    return out


def fmt(value, spec=".3g"):
    return "—" if value is None else format(value, spec)


def markdown(by_problem: dict, flume: dict, costs: dict, machine: str, command: str) -> str:
    lines = ["# Accuracy against cost", "", f"Measured with `{command}` on {machine}.",
             "Wall time is the run's stepping loop (kernels compile in its first steps; blow-up checks every "
             "20 steps and the probes included, no video); the process time adds Python and Taichi start-up. "
             "Particle-steps count fluid particles at the start times steps. Points marked ★ are the cheapest "
             "setting for their error: no other point of the problem is both faster and more accurate.", ""]
    orders = {}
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
            if slope is not None and slope > 0.3 and k is not None:
                lines += ["", f"Cost of a digit along l0: wall time grows as error^-{k:.2f}, so ten times less "
                              f"error costs {10**k:.0f} times the wall time."]
            else:
                lines += ["", "Along l0 the error does not fall steadily here, so there is no digit to buy with l0."]
            if name == "dam_break":
                changes = front_changes(levels)
                lines += ["", "Change of the front between successive levels (RMS over the same reference times of "
                              "the difference in Z, relative to Z_exp): " + ", ".join(
                                  f"{a['label']} to {b['label'].replace('l0 = ', '')}: {d:.4f}"
                                  for (a, b), d in zip(zip(levels, levels[1:]), changes)) + "."]
        lines.append("")
    if costs:
        from tmps.tools.effect_costs import table

        lines += ["## The cost of each effect", "", "Measured with `python -m tmps.tools.effect_costs "
                  f"--l0 {costs['l0']} --steps {costs['steps_timed']} --rounds {costs['rounds']}` "
                  "(the study runs it).", "", table(costs), ""]
    return "\n".join(lines), orders


def plot(by_problem: dict, flume: dict, path: Path) -> None:
    """Error against wall time, one panel per problem and one line per knob (the flume: one line per
    quantity along l0); stars mark the cheapest setting for each error level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    names = list(by_problem)
    columns = min(2, len(names))
    rows_n = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows_n, columns, figsize=(6.2 * columns, 4.6 * rows_n), squeeze=False)
    colours = {"l0": "tab:blue", "dt": "tab:orange", "c": "tab:green", "precision": "tab:red", "effects": "tab:purple"}
    for ax, name in zip(axes.flat, names):
        rows = by_problem[name]
        base = next((r for r in rows if r["knob"] == "l0" and abs(r["l0"] - PROBLEMS[name].l0) < 1e-12), None)
        lines = []  # (label, colour, rows with the error to plot)
        if name == "flume":
            levels = [r for r in rows if r["knob"] == "l0"]
            for (key, q), colour in zip(flume.items(), ("tab:blue", "tab:cyan", "tab:olive")):
                lines.append((q["name"].split(" [")[0], colour, [dict(r, error=r["flume"][key]["error"]) for r in levels]))
        else:
            for knob, colour in colours.items():
                line = [r for r in rows if r["knob"] == knob]
                if knob != "l0" and base is not None and line:
                    line = sorted(line + [base], key=lambda r: r["wall_s"])  # each knob's line passes the base point
                lines.append((knob, colour, line))
        for label, colour, line in lines:
            line = [r for r in line if r["error"] is not None]
            if not line:
                continue
            ax.plot([r["wall_s"] for r in line], [r["error"] for r in line], "o-", color=colour, label=label, ms=4)
            for r in line:
                if r is not base or label == "l0" or name == "flume":
                    ax.annotate(r["label"].replace("l0 = ", ""), (r["wall_s"], r["error"]), fontsize=7,
                                xytext=(4, 3), textcoords="offset points", color=colour)
        front = cheapest(rows)
        ax.plot([r["wall_s"] for r in front], [r["error"] for r in front], "k*", ms=12, mfc="none",
                label="cheapest for its error" + (" (largest of the three)" if name == "flume" else ""))
        if not ax.has_data():  # nothing measured to plot (every point failed)
            ax.set_title(PROBLEMS[name].title + ": no finished point", fontsize=10)
            continue
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # decades only on time; errors keep their minor labels
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("relative difference from the reference" if name == "flume" else "error")
        ax.set_title(PROBLEMS[name].title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.tight_layout()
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
    by_problem, flume = rows_of(points)
    text, orders = markdown(by_problem, flume, costs, machine_description(), command)
    total = time.perf_counter() - t0
    previous = args.out / "study.json"
    if args.report and previous.exists():
        total = json.loads(previous.read_text()).get("total_s", total)
    text += f"\nThe whole study took {total / 60:.1f} minutes{' (the runs it reports)' if args.report else ''}.\n"
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "accuracy_cost.md", text)
    plot(by_problem, flume, args.out / "accuracy_cost.png")
    record = {"command": command, "machine": machine_description(), "total_s": total, "orders": orders,
              "rows": by_problem, "flume": flume, "effect_costs": costs,
              "points": [{k: v for k, v in asdict(p).items() if k != "result"} for p in points]}
    write_json(args.out / "study.json", record)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
