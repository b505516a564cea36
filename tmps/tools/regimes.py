"""The regime map: which flow forms below the drop as the tailwater rises and falls.

    python -m tmps.tools.regimes scenes/undular.py --from 0.10 --to 0.19 --step 0.01 [--levels L1,L2,...] [--observe 10]
        [--independent 0.12,0.14 --pools 0,0.19] [--set name=value ...] [--jobs 2] [--out DIR]

Each branch is one continuous run (``python -m tmps`` with ``h_out`` and ``h_out_levels``): the
rising branch starts with the pool at its lowest level and steps the target up, the falling branch
starts with the pool at its highest level and steps it down, so that each level inherits the flow
of the level before. At every level the controller moves the crest from the weir equation's guess
until the station depth holds (at most ``control_max_time``), the outflow settles, and then the
flow is observed for ``--observe`` seconds: averaged over the whole observation and classified in
regime.WINDOW pieces (tmps/flume/regime.py). Independent runs at a few depths (``--independent``), each
started from each of the pools in ``--pools`` (0: empty), show whether two states exist at one
depth. The runs are points of a sweep (tmps.tools.sweep: ``--jobs`` at once, or on a Dask cluster
with ``--scheduler``), each in DIR/points/<run>; they write checkpoints, a run whose summary.json
exists is not run again, and one with only a checkpoint resumes from it.

Writes DIR/regime_map.csv (one row per level and run), DIR/regime_map.md and DIR/regime_map.png
(depth on x, one lane per branch and pool, colour by verdict, the experiment's and the paper's
depths marked).
"""
import argparse
import json
from pathlib import Path
import sys

import numpy as np

from tmps.flume import regime
from tmps.errors import InputError
from tmps.output.files import save_figure, write_records, write_text
from tmps.scene import load_scene
from tmps.tools.sweep import sweep

EXPERIMENT = {"plunging": 0.1092, "undular": 0.1387}  # the source paper's experiment, tailwater [m]
PAPER_SIMULATION = {"undular": 0.1102, "plunging": 0.1137}  # the source paper's own simulation [m]
COLOURS = {"free overfall": "tab:gray", "jump below the nappe": "tab:brown", "plunging jet": "tab:red",
           "oscillating": "tab:purple", "mixed": "tab:pink", "transitional": "tab:olive",
           "surface jet without a wave train": "tab:cyan", "undular jump": "tab:blue", "no window": "white"}
LAYER_KEYS = (regime.NEAR_BED_U_KEY, regime.UPPER_U_KEY, regime.MIN_BED_U_KEY, "surface_crest_count",
              "froude_at_station")


def _span(reach) -> str:
    return f"{100 * reach[0]:g}-{100 * reach[1]:g} cm"


def levels_between(lo: float, hi: float, step: float) -> list:
    n = int(np.floor((hi - lo) / step + 1e-9))
    return [round(lo + k * step, 6) for k in range(n + 1)]


def branch_points(levels, observe) -> dict:
    """The two continuous runs: rising from the lowest level, falling from the highest."""
    # at most: control_max_time to the freeze, as long again for the hold to hold, the steady check, the observation
    t_end = len(levels) * (2 * 30.0 + 5.0 + observe)
    points = {}
    for name, order in (("rising", levels), ("falling", levels[::-1])):
        points[name] = {"h_out": str(order[0]), "h_out_levels": ",".join(str(v) for v in order[1:]),
                        "h_init": str(order[0]), "average_time": str(observe), "t_end": str(t_end)}
    return points


def independent_points(depths, pools, observe) -> dict:
    return {f"independent_{100 * depth:g}cm_pool_{100 * pool:g}cm": {
        "h_out": str(depth), "h_init": str(pool), "average_time": str(observe), "t_end": "80"}
        for depth in depths for pool in pools}


def rows_of(name: str, run_dir: Path) -> list:
    """The regime map's rows of one run (one per observed level), from its summary.json."""
    path = run_dir / "summary.json"
    if not path.exists():
        return []
    summary = json.loads(path.read_text())
    probes = summary["probes"]
    params = summary["params"]
    levels = probes.get("levels", [])  # every observed level, one for a single-target run
    branch = name if name in ("rising", "falling") else f"pool {100 * params['h_init']:g} cm"
    rows = []
    for k, lv in enumerate(levels):
        r = lv["regime"]
        rows.append({"depth_m": lv["h_out_m"], "target_m": lv["h_out_target_m"], "branch": branch, "run": name,
                     "level": k, "verdict": r["verdict"], "averaged_verdict": r.get("averaged_verdict", r["verdict"]),
                     "windows": r.get("windows", 0), "state_changes": r.get("state_changes", 0),
                     **{f"fraction_{s.replace(' ', '_')}": r.get("window_fractions", {}).get(s, 0.0)
                        for s in regime.STATES},
                     **{key: r.get(key) for key in LAYER_KEYS},
                     "largest_window_departure_m": lv.get("largest_window_departure_m"), "hold_moves": lv.get("hold_moves"),
                     "inflow_profile": params.get("inflow_profile", "uniform"),
                     "crest_m": lv["crest_m"], "t_start_s": lv["t_start_s"], "t_crest_frozen_s": lv["t_crest_frozen_s"],
                     "observed_from_s": lv["average_from_s"], "l0_m": params["l0"], "v_in_m_per_s": params["v_in"],
                     "q_in_m2s": probes["q_in_m2s"]})
    return rows


def write_table(rows: list, out: Path) -> None:
    if not rows:
        return
    write_records(out / "regime_map.csv", rows, ".5g")
    lines = ["| branch | target [cm] | depth [cm] | verdict | windows | plunging | undular | near-bed u | upper u | "
             f"min bed u {_span(regime.REVERSE_BED_REACH)} | crests | Fr station |", "|" + "---|" * 12]
    for r in rows:
        def num(key, fmt):
            return "" if r[key] is None else format(r[key], fmt)
        lines.append(f"| {r['branch']} | {100 * r['target_m']:.2f} | {100 * r['depth_m']:.2f} | {r['verdict']} | "
                     f"{r['windows']} | {r['fraction_plunging_jet']:.2f} | {r['fraction_undular_jump']:.2f} | "
                     f"{num(regime.NEAR_BED_U_KEY, '.3f')} | {num(regime.UPPER_U_KEY, '.3f')} | "
                     f"{num(regime.MIN_BED_U_KEY, '.3f')} | {r['surface_crest_count']} | "
                     f"{num('froude_at_station', '.2f')} |")
    write_text(out / "regime_map.md", "\n".join(lines) + "\n")


def plot(rows: list, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lanes = sorted({r["branch"] for r in rows}, key=lambda b: (b not in ("rising", "falling"), b))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True,
                                      gridspec_kw={"height_ratios": [1, 1.3]})
    for lane_y, lane in enumerate(lanes):
        mine = [r for r in rows if r["branch"] == lane]
        depths = [100 * r["depth_m"] for r in mine]
        top.plot(depths, [lane_y] * len(mine), color="0.8", lw=1, zorder=1)
        for r, d in zip(mine, depths):
            top.scatter(d, lane_y, s=110, color=COLOURS.get(r["verdict"], "black"), edgecolor="k", zorder=2)
        if lane in ("rising", "falling") and len(mine) > 1:
            top.annotate("", xy=(depths[-1], lane_y + 0.25), xytext=(depths[0], lane_y + 0.25),
                         arrowprops={"arrowstyle": "->", "color": "0.4"})
        diff = [(r[regime.UPPER_U_KEY] or np.nan) - (r[regime.NEAR_BED_U_KEY] or np.nan) for r in mine]
        bottom.plot(depths, diff, "o-", label=lane)
    top.set_yticks(range(len(lanes)), lanes)
    top.set_ylim(-0.7, len(lanes) - 0.3)
    for verdict, colour in COLOURS.items():
        if any(r["verdict"] == verdict for r in rows):
            top.scatter([], [], color=colour, edgecolor="k", label=verdict)
    top.legend(fontsize=7, loc="center right", framealpha=0.9)
    top.set_title(f"Regime below the drop against the tailwater depth at the station (q = {1e4 * rows[0]['q_in_m2s']:.0f} cm²/s)")
    margin = regime.MARGIN * rows[0]["v_in_m_per_s"]  # the rule's margin, a fraction of v_in
    bottom.axhline(0.0, color="0.5", lw=0.8)
    bottom.axhline(margin, color="0.5", lw=0.8, ls=":")
    bottom.axhline(-margin, color="0.5", lw=0.8, ls=":")
    bottom.set_ylabel(f"upper-layer u - near-bed u [m/s]\n(x = {_span(regime.REACH)}; dotted: ±margin)")
    bottom.set_xlabel("tailwater depth at x = 100 cm [cm]")
    bottom.legend(fontsize=7)
    for ax in (top, bottom):
        for name, depth in EXPERIMENT.items():
            ax.axvline(100 * depth, color="k", ls="--", lw=1)
        for name, depth in PAPER_SIMULATION.items():
            ax.axvline(100 * depth, color="tab:green", ls="-.", lw=1)
    y_text = len(lanes) - 0.45
    for name, depth in EXPERIMENT.items():
        top.text(100 * depth, y_text, f" experiment {name}\n {100 * depth:.2f} cm", fontsize=7, va="top")
    for name, depth in PAPER_SIMULATION.items():
        top.text(100 * depth, -0.6, f" paper's MPS {name} {100 * depth:.2f} cm", fontsize=7, color="tab:green",
                 rotation=90, va="bottom")
    save_figure(fig, out / "regime_map.png", dpi=110)


def collect(names, out: Path) -> list:
    rows = []
    for name in names:
        rows += rows_of(name, out / "points" / name)
    write_table(rows, out)
    if rows:
        plot(rows, out)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.regimes", description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("--from", dest="lo", type=float, default=0.10, help="lowest target depth [m]")
    ap.add_argument("--to", dest="hi", type=float, default=0.19, help="highest target depth [m]")
    ap.add_argument("--step", type=float, default=0.01, help="between levels [m]")
    ap.add_argument("--levels", default="", help="the levels themselves, comma-separated [m] (instead of --from/--to/--step)")
    ap.add_argument("--observe", type=float, default=10.0, help="observation per level after the steady state [s]")
    ap.add_argument("--independent", default="", help="depths of independent runs, comma-separated [m]")
    ap.add_argument("--pools", default="0,0.19", help="initial pool depths of each independent run [m]")
    ap.add_argument("--branches", default="rising,falling", help="which continuous runs (rising, falling, none)")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, locally")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run them on a Dask cluster (tmps.tools.sweep)")
    ap.add_argument("--checkpoint-every", type=float, default=10.0, metavar="S")
    ap.add_argument("--out", type=Path, default=Path("renders/regimes"))
    args = ap.parse_args(argv)
    bad = [(n, v) for n, v in (("--from", args.lo), ("--to", args.hi), ("--step", args.step), ("--observe", args.observe),
                               ("--jobs", args.jobs)) if not v > 0]
    if bad or args.hi < args.lo or not args.scene.is_file():
        why = (f"{bad[0][0]} {bad[0][1]}: must be > 0" if bad else f"--to {args.hi} must be >= --from {args.lo}"
               if args.hi < args.lo else f"scene file {str(args.scene)!r} does not exist")
        print(f"tmps.tools.regimes: error: {why}", file=sys.stderr)
        return 2
    try:
        levels = ([float(v) for v in args.levels.split(",") if v.strip()] if args.levels.strip()
                  else levels_between(args.lo, args.hi, args.step))
        depths = [float(v) for v in args.independent.split(",") if v.strip()]
        pools = [float(v) for v in args.pools.split(",") if v.strip()]
    except ValueError:
        print("tmps.tools.regimes: error: --levels, --independent and --pools take comma-separated numbers [m]",
              file=sys.stderr)
        return 2
    branches = [b for b in args.branches.split(",") if b in ("rising", "falling")]
    points = {k: v for k, v in branch_points(levels, args.observe).items() if k in branches}
    points.update(independent_points(depths, pools, args.observe))
    for name, point in points.items():  # every run's parameters are checked before any runs
        try:
            load_scene(args.scene, list(args.assignments) + [f"{k}={v}" for k, v in point.items()])
        except InputError as exc:
            print(f"tmps.tools.regimes: error: run {name}: {exc}", file=sys.stderr)
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"tmps.tools.regimes: {len(points)} runs, levels {', '.join(f'{100 * v:g}' for v in levels)} cm, "
          f"observed {args.observe:g} s each, into {args.out}/")
    sweep(args.scene, sets=args.assignments, jobs=args.jobs, scheduler=args.scheduler, out=args.out, points=points,
          checkpoint_every=args.checkpoint_every)
    rows = collect(points, args.out)
    print(f"tmps.tools.regimes: {len(rows)} rows: {args.out / 'regime_map.csv'}, {args.out / 'regime_map.png'}")
    for r in rows:
        print(f"  {r['branch']:>16s}  {100 * r['depth_m']:6.2f} cm  {r['verdict']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
