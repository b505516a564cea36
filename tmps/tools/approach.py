"""The approach flow's effect on the regime: each inflow profile, the tailwater held, independent runs.

    python -m tmps.tools.approach [--profiles uniform,power,log] [--depth 0.1387] [--pools 0.12,0.1387,0.18]
        [--plunging 0.1092] [--observe 10] [--set name=value ...] [--jobs 1] [--out renders/approach]

For each inflow profile (tmps.effects.inflow: ``uniform``, ``power``, ``log``) the undular scene is
run at the tailwater ``--depth`` from each starting pool of ``--pools`` (independent runs: a
different pool gives a different start-up, so the runs differ as much as round-off and history make
them), each observed for ``--observe`` seconds with the tailwater held (tmps.flume.tailwater), and
once at the plunging case's ``--plunging`` tailwater (the plunging scene's numbers: pool at the
target, observed 4 s). The runs are points of a sweep (tmps.tools.sweep), each in DIR/points/<run>;
a run whose summary.json exists is not run again.

Writes DIR/approach.csv (one row per run), DIR/approach.md (the rows and, per profile, the
undular windows' fraction over the independent runs: mean, least and most) and DIR/approach.png
(the prescribed and measured profiles at the inlet and the step edge; the verdict of each run).
"""
import argparse
import json
from pathlib import Path
import sys

import numpy as np

from tmps.catalogue import packaged
from tmps.effects.inflow import PROFILES
from tmps.errors import InputError
from tmps.flume import regime
from tmps.output.files import save_figure, write_records, write_text
from tmps.scene import load_scene
from tmps.tools.regimes import COLOURS, rows_of
from tmps.tools.sweep import sweep

PLUNGING_OBSERVE = 4.0  # the plunging scene's average_time [s]


def points_of(profiles, depth, pools, plunging, observe) -> dict:
    points = {}
    for profile in profiles:
        for pool in pools:
            points[f"{profile}_{100 * depth:g}cm_pool_{100 * pool:g}cm"] = {
                "inflow_profile": profile, "h_out": f"{depth:g}", "h_init": f"{pool:g}", "average_time": f"{observe:g}",
                "t_end": "90"}
        if plunging:
            points[f"{profile}_plunging_{100 * plunging:g}cm"] = {
                "inflow_profile": profile, "h_out": f"{plunging:g}", "h_init": f"{plunging:g}",
                "average_time": f"{PLUNGING_OBSERVE:g}", "t_end": "90"}
    return points


def row_of(name: str, point: dict, folder: Path) -> dict:
    rows = rows_of(name, folder)
    if not rows:
        return {"run": name, "profile": point["inflow_profile"], "target_m": float(point["h_out"]),
                "pool_m": float(point["h_init"]), "verdict": "not run"}
    r = rows[-1]
    probes = json.loads((folder / "summary.json").read_text())["probes"]
    thirds = probes.get("approach_thirds_u_m_per_s", {})
    out = {"run": name, "profile": point["inflow_profile"], "target_m": r["target_m"], "pool_m": float(point["h_init"]),
           "depth_m": r["depth_m"], "largest_window_departure_m": r["largest_window_departure_m"],
           "hold_moves": r["hold_moves"], "verdict": r["verdict"], "windows": r["windows"],
           **{k: r[k] for k in r if k.startswith("fraction_")},
           **{k: r.get(k) for k in (regime.NEAR_BED_U_KEY, regime.UPPER_U_KEY, regime.MIN_BED_U_KEY,
                                     "surface_crest_count", "froude_at_station")},
           "inlet_largest_departure": probes.get("approach_inlet_largest_departure")}
    for section in ("prescribed", "inlet", "mid_reach", "step_edge"):
        low, high = thirds.get(section) or (None, None)
        out[f"{section}_lower_third_u_m_per_s"], out[f"{section}_upper_third_u_m_per_s"] = low, high
    return out


def _num(value, scale=1.0, fmt=".2f") -> str:
    return "" if value is None else format(scale * value, fmt)


def markdown(rows: list, depth: float) -> str:
    lines = ["| profile | run | pool [cm] | target [cm] | depth [cm] | largest window departure [mm] | verdict | "
             "undular | transitional | plunging | crests | near-bed u | upper u | min bed u | "
             "step edge lower / upper third u | inlet departure |", "|" + "---|" * 16]
    for r in rows:
        if r["verdict"] == "not run":
            lines.append(f"| {r['profile']} | {r['run']} | {100 * r['pool_m']:g} | {100 * r['target_m']:g} | | | not run |"
                         + " |" * 9)
            continue
        lines.append(
            f"| {r['profile']} | {r['run']} | {100 * r['pool_m']:g} | {100 * r['target_m']:.2f} | {100 * r['depth_m']:.2f} | "
            f"{_num(r['largest_window_departure_m'], 1000, '.2f')} | {r['verdict']} | {r['fraction_undular_jump']:.2f} | "
            f"{r['fraction_transitional']:.2f} | {r['fraction_plunging_jet']:.2f} | {r['surface_crest_count']} | "
            f"{_num(r[regime.NEAR_BED_U_KEY], 1, '.3f')} | {_num(r[regime.UPPER_U_KEY], 1, '.3f')} | "
            f"{_num(r[regime.MIN_BED_U_KEY], 1, '.3f')} | {_num(r['step_edge_lower_third_u_m_per_s'], 1, '.2f')} / "
            f"{_num(r['step_edge_upper_third_u_m_per_s'], 1, '.2f')} | {_num(r['inlet_largest_departure'], 100, '.1f')}% |")
    lines += ["", f"Per profile, at {100 * depth:g} cm: the independent runs' fraction of undular windows.", "",
              "| profile | runs | undular verdicts | undular fraction: mean (least-most) | largest window departure [mm] |",
              "|---|---|---|---|---|"]
    for profile, mine in per_profile(rows, depth).items():
        fractions = [r["fraction_undular_jump"] for r in mine]
        departures = [r["largest_window_departure_m"] for r in mine if r["largest_window_departure_m"] is not None]
        lines.append(f"| {profile} | {len(mine)} | {sum(r['verdict'] == 'undular jump' for r in mine)} | "
                     f"{np.mean(fractions):.2f} ({min(fractions):.2f}-{max(fractions):.2f}) | "
                     f"{_num(max(departures) if departures else None, 1000)} |" if mine else f"| {profile} | 0 | | | |")
    return "\n".join(lines) + "\n"


def per_profile(rows: list, depth: float) -> dict:
    out = {}
    for r in rows:
        out.setdefault(r["profile"], [])
        if r["verdict"] != "not run" and abs(r["target_m"] - depth) < 1e-9:
            out[r["profile"]].append(r)
    return out


def figure(path: Path, rows: list, points: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True, gridspec_kw={"width_ratios": [1, 1.4]})
    shown = set()
    for name, point in points.items():
        profile = point["inflow_profile"]
        csv_path = out / "points" / name / "approach_profile.csv"
        if profile in shown or not csv_path.exists():
            continue
        shown.add(profile)
        data = np.genfromtxt(csv_path, delimiter=",", names=True)
        h = 100 * data["height_above_upstream_bed_m"]
        line, = left.plot(data["u_prescribed_m_per_s"], h, "-", lw=2, label=f"{profile}: prescribed")
        left.plot(data["u_inlet_m_per_s"], h, "o", color=line.get_color(), ms=4, label=f"{profile}: at the inlet")
        left.plot(data["u_step_edge_m_per_s"], h, "s--", color=line.get_color(), ms=4, mfc="none",
                  label=f"{profile}: at the step edge")
    left.set_xlabel("u [m/s]")
    left.set_ylabel("height above the upstream bed [cm]")
    left.set_title("The approach flow (averaged over each profile's first run)", fontsize=9)
    left.legend(fontsize=7)
    left.grid(alpha=0.3)
    profiles = list(dict.fromkeys(r["profile"] for r in rows))
    for lane, profile in enumerate(profiles):
        mine = [r for r in rows if r["profile"] == profile and r["verdict"] != "not run"]
        for r in mine:
            right.scatter(100 * r["depth_m"], lane, s=140, color=COLOURS.get(r["verdict"], "black"), edgecolor="k", zorder=2)
            right.annotate(f"{r['fraction_undular_jump']:.1f}", (100 * r["depth_m"], lane), textcoords="offset points",
                           xytext=(0, 9), ha="center", fontsize=7)
    for verdict, colour in COLOURS.items():
        if any(r["verdict"] == verdict for r in rows):
            right.scatter([], [], color=colour, edgecolor="k", label=verdict)
    right.set_yticks(range(len(profiles)), profiles)
    right.set_ylim(-0.7, len(profiles) - 0.3)
    right.axvline(13.87, color="k", ls="--", lw=1)
    right.axvline(10.92, color="k", ls="--", lw=1)
    right.set_xlabel("tailwater depth at the station, mean over the observation [cm]")
    right.set_title("Verdict of each run (number: its fraction of undular windows); dashed: the experiment", fontsize=9)
    right.legend(fontsize=7, loc="center")
    save_figure(fig, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.approach", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profiles", default=",".join(PROFILES), help=f"inflow profiles, comma-separated ({', '.join(PROFILES)})")
    ap.add_argument("--depth", type=float, default=0.1387, help="tailwater of the independent runs [m]")
    ap.add_argument("--pools", default="0.12,0.1387,0.18", help="starting pool of each independent run [m]")
    ap.add_argument("--plunging", type=float, default=0.1092, help="the plunging case's tailwater [m] (0: none)")
    ap.add_argument("--observe", type=float, default=10.0, help="observation of each independent run [s]")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, locally")
    ap.add_argument("--out", type=Path, default=Path("renders/approach"))
    args = ap.parse_args(argv)
    scene = packaged()["undular"]
    try:
        profiles = [v.strip() for v in args.profiles.split(",") if v.strip()]
        pools = [float(v) for v in args.pools.split(",") if v.strip()]
        bad = [p for p in profiles if p not in PROFILES]
        if bad or not profiles:
            raise InputError(f"--profiles {args.profiles!r}: choose among {', '.join(PROFILES)}")
        if not args.observe > 0 or args.jobs < 1 or not pools:
            raise InputError("--observe must be > 0 s, --jobs >= 1 and --pools name at least one pool")
        points = points_of(profiles, args.depth, pools, args.plunging, args.observe)
        for name, point in points.items():  # every run's parameters are checked before any runs
            load_scene(scene, list(args.assignments) + [f"{k}={v}" for k, v in point.items()])
    except (InputError, ValueError) as exc:
        print(f"python -m tmps.tools.approach: error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    sweep(scene, sets=args.assignments, jobs=args.jobs, out=args.out, points=points, checkpoint_every=10.0)
    rows = [row_of(name, point, args.out / "points" / name) for name, point in points.items()]
    write_records(args.out / "approach.csv", rows, ".5g")
    text = markdown(rows, args.depth)
    write_text(args.out / "approach.md", text)
    figure(args.out / "approach.png", rows, points, args.out)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
