"""Command line: ``python -m tmps SCENE [--set name=value ...] [options]``; ``python -m tmps --list``.

SCENE is the name of a packaged scene (``plunging``) or the path to a scene file."""
import argparse
import sys
from pathlib import Path

from tmps.errors import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_STOPPED = 3


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m tmps", description="Run a tmps scene (2D E-MPS free-surface flow) "
                                 "and write its video, probes and summary.json under renders/<scene>/.")
    ap.add_argument("scene", nargs="?", help="a packaged scene by name (e.g. plunging; see --list) or the path to a "
                    "scene file (e.g. scenes/dam_break.py or your own)")
    ap.add_argument("--list", action="store_true", help="list the packaged scenes and exit")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE",
                    help="override a scene parameter (repeatable); unknown names are an error")
    ap.add_argument("--arch", choices=["cpu", "cuda", "vulkan"], default="cpu", help="Taichi backend (default cpu)")
    ap.add_argument("--fp64", action="store_true", help="double precision (default f32)")
    ap.add_argument("--t-end", type=float, default=None, metavar="S", help="simulated time in s (overrides t_end)")
    ap.add_argument("--out", type=Path, default=None, metavar="DIR", help="output folder (default renders/<scene>)")
    ap.add_argument("--no-video", action="store_true", help="skip rendering and the MP4")
    ap.add_argument("--checkpoint-every", type=float, default=None, metavar="S",
                    help="write DIR/checkpoint.npz every S simulated seconds and at the end")
    ap.add_argument("--vtk-every", type=float, default=None, metavar="S",
                    help="ParaView snapshots (DIR/particles.pvd, DIR/vtk/*.vtu) every S simulated seconds")
    ap.add_argument("--resume", type=Path, default=None, metavar="FILE",
                    help="continue from a checkpoint of the same scene and parameters (--t-end may grow)")
    return ap


def _print_summary(summary: dict) -> None:
    keys = ["scene", "status", "arch", "precision", "steps", "simulated_time_s", "wall_time_s", "ns_per_particle_step",
            "particle_steps_per_s", "max_speed_m_per_s", "max_courant_flow", "courant_acoustic",
            "min_n_over_n0", "max_n_over_n0"]
    for key in keys:
        value = summary.get(key)
        print(f"  {key:22s} {value:.6g}" if isinstance(value, float) else f"  {key:22s} {value}")
    print(f"  {'lattice':22s} " + ", ".join(f"{k} = {v:.6g}" for k, v in summary["lattice"].items()))
    print(f"  {'particles':22s} " + ", ".join(f"{k} {v}" for k, v in summary["particles_initial"].items()))
    for key, value in summary["probes"].items():
        if isinstance(value, (int, float)):
            print(f"  {key:22s} {value:.6g}")


def list_scenes() -> None:
    from tmps import catalogue

    scenes = catalogue.packaged()
    if not scenes:
        print(f"tmps: no packaged scenes in {catalogue.FOLDER}", file=sys.stderr)
    width = max((len(name) for name in scenes), default=0)
    for name, path in scenes.items():
        print(f"{name:{width}s}  {catalogue.summary(path)}")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if args.list:
        list_scenes()
        return 0
    if args.scene is None:
        print("tmps: error: give a scene (a packaged scene's name or a scene file; python -m tmps --list)", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from tmps.scene import load_scene

        typed = {} if args.t_end is None else {"t_end": args.t_end}
        scene = load_scene(args.scene, args.assignments, **typed)
    except InputError as exc:
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    for flag, value in (("--checkpoint-every", args.checkpoint_every), ("--vtk-every", args.vtk_every)):
        if value is not None and not value > 0:
            print(f"tmps: error: {flag} {value}: must be > 0 s", file=sys.stderr)
            return EXIT_BAD_INPUT

    from tmps import runtime
    from tmps.runner import run_scene

    runtime.init(args.arch, args.fp64)
    if args.arch != "cpu" and runtime.serialize_light_loops():
        print(f"tmps: note: --arch {args.arch} is not available here; Taichi runs on {runtime.arch_name()}",
              file=sys.stderr)
    out_dir = args.out if args.out is not None else Path("renders") / scene.name
    try:
        summary = run_scene(scene, out_dir, video=not args.no_video, progress=True,
                            checkpoint_every=args.checkpoint_every, resume=args.resume, vtk_every=args.vtk_every)
    except InputError as exc:  # a checkpoint that does not fit
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"tmps: {scene.name}: {summary['status']}; outputs in {out_dir}/")
    _print_summary(summary)
    if summary["status"] == "interrupted":
        return EXIT_INTERRUPTED
    if summary["status"].startswith("stopped"):
        return EXIT_STOPPED
    return 0
