"""The run time of each packaged scene, as a user runs it: ``python -m tmps SCENE`` with its video,
one scene at a time, so that each has the machine's cores to itself.

    python -m tmps.tools.scene_times [--scenes plunging,dam_break] [--out renders/scene_times]
                                     [--no-video] [--set [SCENE:]NAME=VALUE ...] [--repeats N]

Each scene runs in a fresh process from an empty output folder (``OUT/SCENE``); its wall time is
the command's, start-up and Taichi's compilation included, and beside it the summary's simulated
time, steps, status and ns per fluid particle-step. With ``--repeats N`` the scenes take turns N
times (the machine's speed drifts: turns spread the drift over all of them) and the figures are
the medians. ``--set NAME=VALUE`` is given to every scene, ``--set SCENE:NAME=VALUE`` to that one
(``--set t_end=4 --set bed_protection:release_at=2``). Written: ``OUT/scene_times.csv`` and a Markdown table on standard output (the
README's scenes table quotes it).
"""
import argparse
import json
from pathlib import Path
import statistics
import subprocess
import sys
import time

from tmps import catalogue
from tmps.output.files import write_csv


def sets_for(name: str, assignments) -> list:
    """The NAME=VALUE assignments for scene ``name``: those given to every scene, and those given to it
    as ``SCENE:NAME=VALUE``."""
    out = []
    for item in assignments:
        scene, colon, rest = item.partition(":")
        if not colon or "=" in scene:  # for every scene
            out.append(item)
        elif scene == name:
            out.append(rest)
    return out


def time_scene(name: str, out: Path, video: bool, assignments) -> dict:
    """One scene's run, timed from the command's start to its end."""
    folder = out / name
    command = [sys.executable, "-m", "tmps", name, "--out", str(folder)] + (["--no-video"] if not video else [])
    for item in sets_for(name, assignments):
        command += ["--set", item]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    return {"scene": name, "wall_s": wall, "returncode": done.returncode, "status": summary.get("status", "no summary"),
            "simulated_s": summary.get("simulated_time_s"), "steps": summary.get("steps"),
            "ns_per_particle_step": summary.get("ns_per_particle_step")}


def minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{int(seconds // 60)} min {seconds % 60:.0f} s"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.scene_times", description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="", help="comma-separated scene names (default: every packaged scene)")
    ap.add_argument("--out", type=Path, default=Path("renders") / "scene_times")
    ap.add_argument("--no-video", action="store_true", help="run without the video")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE",
                    help="a parameter for every scene, or SCENE:NAME=VALUE for one (repeatable)")
    ap.add_argument("--repeats", type=int, default=1, help="turns of all the scenes; the medians are reported")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    known = catalogue.packaged()
    names = [n for n in args.scenes.split(",") if n] or list(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        ap.error(f"--scenes: no packaged scene {', '.join(unknown)}; packaged: {', '.join(known)}")
    args.out.mkdir(parents=True, exist_ok=True)
    runs = {name: [] for name in names}
    for _ in range(args.repeats):
        for name in names:
            runs[name].append(time_scene(name, args.out, not args.no_video, args.assignments))
            r = runs[name][-1]
            print(f"{name}: {minutes(r['wall_s'])}, {r['ns_per_particle_step'] or 0:.0f} ns per fluid particle-step, "
                  f"{r['status']}", file=sys.stderr, flush=True)
    rows = []
    for name, mine in runs.items():
        row = dict(mine[-1], returncode=max(r["returncode"] for r in mine))
        for key in ("wall_s", "ns_per_particle_step"):
            values = [r[key] for r in mine if r[key] is not None]
            row[key] = statistics.median(values) if values else None
        rows.append(row)
    write_csv(args.out / "scene_times.csv", ["scene", "wall_s", "simulated_s", "steps", "ns_per_particle_step", "status"],
              [(r["scene"], f"{r['wall_s']:.1f}", r["simulated_s"], r["steps"],
                f"{r['ns_per_particle_step']:.0f}" if r["ns_per_particle_step"] else "", r["status"]) for r in rows])
    print("| scene | run time | simulated | steps | ns per fluid particle-step | status |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        simulated = f"{r['simulated_s']:.1f} s" if r["simulated_s"] is not None else "-"
        ns = f"{r['ns_per_particle_step']:.0f}" if r["ns_per_particle_step"] else "-"
        print(f"| `{r['scene']}` | {minutes(r['wall_s'])} | {simulated} | {r['steps']} | {ns} | {r['status']} |")
    return 0 if all(r["returncode"] == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
