"""The apron's stability over tailwater: below the drop, at which tailwater an apron of blocks holds,
which block moves first and when, beside the Isbash critical velocity.

    python -m tmps.tools.apron [--levels 0.1092,0.12,...] [--set name=value ...] [--jobs 1]
        [--regimes REGIME_MAP.csv] [--release 10] [--observe 3] [--controlled] [--out DIR]

Each level is one independent run of scenes/bed_protection.py (a point of tmps.tools.sweep, in
DIR/points/<point>). By default the weir's crest is the one the fixed-bed flume found for that
tailwater (tmps/data/fixed_bed_crests.csv, the rising branch of docs/regime_map.csv at l0 = 5 mm,
for the paper's flume only: another step, inflow, weir or station is refused; or the rising branch
of the regime map ``--regimes``, made for that flume), fixed from the start; the blocks are held
until ``--release`` s, when the flow has long settled, and then observed for ``--observe`` s. With
``--controlled`` the controller sets the crest instead (``tailwater_set_by=controller``), and the
blocks are freed when the observation begins (slower, and with an apron on the bed the controller
does not settle). Per level it reports the apron's verdict, the blocks that moved, the first to move
and when, and, from the same run while its blocks were held (a fixed bed of the apron's shape), the
speed of the water in the layer one block deep above each block (``approach_speed_m_per_s``).
Beside it, Isbash's critical velocity for a block of size d and relative density Delta =
rho_block / rho_water - 1,

    U_c = C sqrt(2 g Delta d),   C = 0.86 (high turbulence) and 1.20 (low turbulence),

and which blocks' approach speed exceeds it; and how fast the blocks still crept at the end, with
the block that at its creep would move soonest. The flow's regime at each level is the fixed-bed flume's
(the same table, measured with the same numerics), since the blocks fill the
bed cells the regime's near-bed velocity is measured in.

Writes DIR/apron.csv (one row per level), DIR/apron.md and DIR/apron.png (top: approach speed above
each block per level, U_c for both C, the blocks that moved marked; bottom: per level, the largest
displacement of a block against half and a tenth of its size, the verdict and the regime).
"""
import argparse
import json
import math
from pathlib import Path
import sys

import numpy as np

from tmps.catalogue import packaged
from tmps.errors import InputError
from tmps.flume.tailwater import check_fixed_bed_flume, fixed_bed_crests
from tmps.output.files import save_figure, write_records, write_text
from tmps.scene import load_scene
from tmps.tools.sweep import point_key, sweep

LEVELS = (0.1092, 0.12, 0.13, 0.1387, 0.15, 0.165)  # the regime map's levels [m]
ISBASH_C = {"high turbulence": 0.86, "low turbulence": 1.20}
G = 9.81
RHO_WATER = 1000.0


def isbash(density: float, size: float, c: float) -> float:
    """Isbash's critical velocity C sqrt(2 g Delta d) [m/s]."""
    return c * math.sqrt(2.0 * G * max(density / RHO_WATER - 1.0, 0.0) * size)


def fixed_bed_levels(path: Path = None) -> dict:
    """target depth -> (verdict, crest [m], measured depth [m]): from a regime map's csv, its rising
    branch, or with no path the fixed-bed crests that ship with tmps (tmps.flume.tailwater)."""
    if path is None:
        return {round(float(r["target_m"]), 4): (str(r["verdict"]), float(r["crest_m"]), float(r["depth_m"]))
                for r in fixed_bed_crests()}
    if not Path(path).exists():
        return {}
    rows = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    out = {}
    for r in rows:
        if str(r["branch"]) == "rising" and round(float(r["target_m"]), 4) not in out:
            out[round(float(r["target_m"]), 4)] = (str(r["averaged_verdict"]), float(r["crest_m"]), float(r["depth_m"]))
    return out


def level_row(level: float, summary: dict, params, regimes: dict) -> dict:
    """One level's row: the apron's verdict and the Isbash comparison."""
    probes = summary.get("probes", {}) if summary else {}
    bodies = probes.get("bodies") or {}
    blocks = bodies.get("blocks", [])
    size, density = params.block_size, params.block_density
    u_c = {name: isbash(density, size, c) for name, c in ISBASH_C.items()}
    speeds = [b.get("approach_speed_m_per_s") for b in blocks]
    speeds = [np.nan if s is None else float(s) for s in speeds]
    moved = [b["id"] for b in blocks if b["moved"]]
    began = [b["id"] for b in blocks if b["t_first_motion_s"] is not None]
    first = bodies.get("first_to_move")
    x_of = {b["id"]: b["start_m"][0] for b in blocks}
    row = {"target_m": level, "h_out_m": probes.get("h_out_m"), "status": summary.get("status") if summary else "failed",
           "regime_fixed_bed": regimes.get(round(level, 4), ("",))[0], "verdict": bodies.get("verdict", ""),
           "blocks": bodies.get("count"), "moved": bodies.get("moved"), "moved_ids": " ".join(map(str, moved)),
           "began_to_move_ids": " ".join(map(str, began)), "first_to_move": first,
           "first_x_m": x_of.get(first) if first is not None else None,
           "t_first_motion_s": bodies.get("t_first_motion_s"), "observed_s": bodies.get("observed_s"),
           "largest_displacement_m": max((b["largest_displacement_m"] for b in blocks), default=None),
           "largest_creep_m_per_s": bodies.get("largest_creep_m_per_s"), "next_to_move": bodies.get("next_to_move"),
           "next_to_move_in_s": bodies.get("next_to_move_in_s"),
           "largest_approach_speed_m_per_s": float(np.nanmax(speeds)) if speeds and np.isfinite(speeds).any() else None,
           "at_block": int(np.nanargmax(speeds)) if speeds and np.isfinite(speeds).any() else None,
           "u_c_high_turbulence_m_per_s": u_c["high turbulence"], "u_c_low_turbulence_m_per_s": u_c["low turbulence"],
           "over_u_c_high_ids": " ".join(str(k) for k, s in enumerate(speeds) if s > u_c["high turbulence"]),
           "over_u_c_low_ids": " ".join(str(k) for k, s in enumerate(speeds) if s > u_c["low turbulence"]),
           "largest_overlap_over_l0": summary.get("bodies_largest_overlap_over_l0") if summary else None,
           "wall_time_s": summary.get("wall_time_s") if summary else None}
    row["_speeds"], row["_x"], row["_moved"] = speeds, [x_of[k] for k in sorted(x_of)], moved
    return row


def markdown(rows: list, params) -> str:
    u = rows[0]
    lines = [f"Blocks: {100 * params.block_size:g} cm, {params.block_density:g} kg/m^3, friction "
             f"{params.body_friction:g}, from x = {100 * params.apron_start:g} to {100 * params.apron_end:g} cm; "
             f"l0 = {1000 * params.l0:g} mm. Isbash U_c = {u['u_c_high_turbulence_m_per_s']:.3f} m/s (C = 0.86) and "
             f"{u['u_c_low_turbulence_m_per_s']:.3f} m/s (C = 1.20).", "",
             "| tailwater target [cm] | measured [cm] | regime (fixed bed) | verdict | blocks moved | first to move "
             "(x) | after [s] | largest approach speed [m/s] (block) | blocks over U_c (0.86 / 1.20) | creep at the "
             "end [cm/s]: next to move, in [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        first = (f"{r['first_to_move']} ({100 * r['first_x_m']:.1f} cm)" if r["first_to_move"] is not None else "none")
        after = f"{r['t_first_motion_s']:.2f}" if r["t_first_motion_s"] is not None else "-"
        h = f"{100 * r['h_out_m']:.2f}" if r["h_out_m"] is not None else "-"
        speed = (f"{r['largest_approach_speed_m_per_s']:.3f} ({r['at_block']})"
                 if r["largest_approach_speed_m_per_s"] is not None else "-")
        creep = f"{100 * r['largest_creep_m_per_s']:.3f}" if r["largest_creep_m_per_s"] is not None else "-"
        if r["next_to_move"] is not None:
            creep += f": block {r['next_to_move']}, {r['next_to_move_in_s']:.1f}"
        lines.append(f"| {100 * r['target_m']:.2f} | {h} | {r['regime_fixed_bed'] or '-'} | {r['verdict'] or r['status']} | "
                     f"{r['moved_ids'] or 'none'} | {first} | {after} | {speed} | "
                     f"{r['over_u_c_high_ids'] or 'none'} / {r['over_u_c_low_ids'] or 'none'} | {creep} |")
    return "\n".join(lines) + "\n"


def figure(path: Path, rows: list, params) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7.5), constrained_layout=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(rows):
        if not r["_x"]:
            continue
        colour = cmap(k / max(len(rows) - 1, 1))
        x = 100 * np.array(r["_x"])
        top.plot(x, r["_speeds"], "o-", color=colour, ms=3, lw=1, label=f"{100 * r['target_m']:.2f} cm")
        moved = [i for i in r["_moved"]]
        if moved:
            top.plot(x[moved], np.array(r["_speeds"])[moved], "x", color="tab:red", ms=9, mew=2)
    for name, c in ISBASH_C.items():
        top.axhline(isbash(params.block_density, params.block_size, c), color="0.3", ls="--" if c < 1 else ":", lw=1,
                    label=f"Isbash U_c, C = {c:g} ({name})")
    top.plot([], [], "x", color="tab:red", ms=9, mew=2, label="block moved")
    top.set_xlabel("block centre x from the step [cm]")
    top.set_ylabel("approach speed above the block [m/s]")
    top.set_title(f"apron of {100 * params.block_size:g} cm blocks, {params.block_density:g} kg/m³: the flow over each "
                  "block while held, against Isbash", fontsize=10)
    top.legend(fontsize=7, ncol=2)
    depth = [100 * r["target_m"] for r in rows]
    shift = [100 * (r["largest_displacement_m"] or 0.0) for r in rows]
    size = 100 * params.block_size
    bottom.bar(depth, shift, width=0.5, color=["tab:red" if r["moved"] else "tab:green" for r in rows])
    bottom.axhline(0.5 * size, color="tab:red", ls="--", lw=1, label="half the block's size: moved")
    bottom.axhline(0.1 * size, color="0.4", ls=":", lw=1, label="a tenth: began to move")
    top_of = max(max(shift, default=0.0), 0.5 * size) * 1.45
    for d, r, h in zip(depth, rows, shift):
        bottom.text(d, h + 0.02 * top_of, f"{r['verdict'] or r['status']}\n{r['moved'] or 0} moved\n{r['regime_fixed_bed']}",
                    ha="center", va="bottom", fontsize=7)
    bottom.set_xlabel("tailwater depth target [cm]")
    bottom.set_ylabel("largest displacement of a block [cm]")
    bottom.set_ylim(0, top_of)
    bottom.legend(fontsize=7, loc="upper right")
    save_figure(fig, path)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.apron", description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", default=",".join(f"{x:g}" for x in LEVELS), help="tailwater targets [m], comma-separated")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, locally")
    ap.add_argument("--regimes", type=Path, default=None,
                    help="a fixed-bed regime map (regime_map.csv) for the crests and verdicts; default: tmps's own, at 5 mm")
    ap.add_argument("--release", type=float, default=10.0, help="blocks held until then [s] (fixed crests)")
    ap.add_argument("--observe", type=float, default=3.0, help="observation after the release [s] (fixed crests)")
    ap.add_argument("--controlled", action="store_true", help="the controller sets the crest; blocks free at the observation")
    ap.add_argument("--out", type=Path, default=Path("renders/apron"))
    args = ap.parse_args(argv)
    scene = packaged()["bed_protection"]
    regimes = fixed_bed_levels(args.regimes)
    try:
        levels = [float(x) for x in args.levels.split(",") if x.strip()]
        points = {}
        for level in levels:
            if args.controlled:
                point = {"h_out": f"{level:g}", "tailwater_set_by": "controller", "hold_gain": "0.5", "release_at": "none",
                         "t_end": "60"}
            else:
                if round(level, 4) not in regimes:
                    raise InputError(f"levels = {level:g}: {args.regimes or 'the fixed-bed crests'} have no crest for it; "
                                     f"choose among {sorted(regimes)} or use --controlled")
                point = {"h_out": "none", "h_weir": f"{regimes[round(level, 4)][1]:.5f}",
                         "release_at": f"{args.release:g}", "t_end": f"{args.release + args.observe:g}",
                         "average_time": "60"}
            points[point_key({"h_out": f"{level:g}"})] = point
            load_scene(scene, args.assignments + [f"{k}={v}" for k, v in point.items()])  # checked before anything runs
        params = load_scene(scene, args.assignments + [f"{k}={v}" for k, v in points[next(iter(points))].items()]).params
        if args.regimes is None and not args.controlled:
            check_fixed_bed_flume(params)  # the shipped crests are the paper's flume's only
    except (InputError, ValueError) as exc:
        print(f"python -m tmps.tools.apron: error: {exc}", file=sys.stderr)
        return 2
    sweep(scene, points=points, sets=args.assignments, jobs=args.jobs, out=args.out)
    rows = []
    for level in levels:
        path = args.out / "points" / point_key({"h_out": f"{level:g}"}) / "summary.json"
        summary = json.loads(path.read_text()) if path.exists() else None
        rows.append(level_row(level, summary, params, regimes))
    public = [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
    write_records(args.out / "apron.csv", public, ".6g")
    write_text(args.out / "apron.md", markdown(rows, params))
    figure(args.out / "apron.png", rows, params)
    print(markdown(rows, params))
    return 0


if __name__ == "__main__":
    sys.exit(main())
