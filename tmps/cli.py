"""Command line: ``python -m tmps SCENE [--set name=value ...] [options]``; ``python -m tmps --list``.

SCENE is the name of a packaged scene (``plunging``) or the path to a scene file.

Exit codes: 0 the run finished (or ``--check`` found nothing wrong); 2 bad input (a parameter, the
scene file, the output folder, the checkpoint), before anything ran; 3 the run was stopped by a
check (a blow-up: ``last_good.npz``); 4 an output could not be written (a full disk, a file size
limit): the message names the file, and the files written before it stay valid; 130 stopped by
SIGINT (Ctrl-C), 143 by SIGTERM (a batch scheduler, a Dask nanny), 129 by SIGHUP (the terminal
closed, or the sweep or worker that started the run died): the step finished, the outputs
complete, a checkpoint written with ``--checkpoint-every``.
"""
import argparse
import os
import signal
import sys
from pathlib import Path

from tmps.errors import InputError, OutputError
from tmps.simulation import stop_requests

EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3
EXIT_OUTPUT_FAILED = 4
EXIT_SIGNAL = {name: 128 + int(getattr(signal, name)) for name in ("SIGHUP", "SIGINT", "SIGTERM")}  # 129, 130, 143
EXIT_INTERRUPTED = EXIT_SIGNAL["SIGINT"]


class _Parser(argparse.ArgumentParser):
    """A bad option is an InputError (one line, exit code 2), not argparse's usage and exit."""

    def error(self, message):
        raise InputError(f"{message} (python -m tmps --help)")


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m tmps", description="Run a tmps scene (2D E-MPS free-surface flow) "
                                 "and write its video, probes and summary.json under renders/<scene>/.")
    ap.add_argument("scene", nargs="?", help="a packaged scene by name (e.g. plunging; see --list) or the path to a "
                    "scene file (e.g. scenes/dam_break.py or your own)")
    ap.add_argument("--list", action="store_true", help="list the packaged scenes and exit")
    ap.add_argument("--help-params", action="store_true", help="list every parameter of the scene that --set may "
                    "change, the scene's own and each effect's, with its default, range and meaning, and exit")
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
    ap.add_argument("--monitor-every", type=float, default=None, metavar="S",
                    help="record resident memory and ns per particle-step every S seconds of wall time "
                    "(DIR/resources.csv)")
    ap.add_argument("--check", action="store_true", help="check the scene, its parameters, the output folder and "
                    "the checkpoint to resume from, then exit without running (0: the run would start)")
    return ap


def check_out_dir(path: Path) -> None:
    """The output folder must be a folder that exists or can be made, and be writable; checked
    without creating anything."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {str(path)!r}: is a file, not a folder; name a folder (made if missing)")
    ancestor = path
    while not ancestor.exists():
        if ancestor.parent == ancestor:
            break
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(f"--out {str(path)!r}: cannot be made, {str(ancestor)!r} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"--out {str(path)!r}: cannot write in {str(ancestor)!r} (permission denied)")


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


def field_notes(cls) -> dict:
    """A dataclass's own fields and the comment beside each in its source (comment lines right below
    a field continue its note): name -> note."""
    import inspect
    import re

    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    notes, last = {}, None
    for line in lines:
        field = re.match(r"^    (\w+)\s*:[^#]*?(?:#\s*(.*))?$", line)
        if field and not line.lstrip().startswith("#"):
            last = field.group(1)
            notes[last] = (field.group(2) or "").strip()
        elif last and re.match(r"^    #", line):
            notes[last] = (notes[last] + " " + line.strip()[1:].strip()).strip()
        elif line.strip():
            last = None
    return notes


def print_parameters(scene_arg, assignments) -> None:
    """Every parameter of the scene, grouped: the scene's own (by the class that declares it), those
    every scene has, and each effect's (marked where these parameters switch the effect on)."""
    from dataclasses import MISSING, fields
    import inspect

    from tmps.scene import EFFECTS, CoreParams, SceneParams, load_scene

    scene = load_scene(scene_arg, assignments)
    params_cls = type(scene.params)  # the scene file's Params
    values = {f.name: (f.default if f.default is not MISSING else None) for f in fields(params_cls)}
    on = set(scene.effect_names)
    print(f"{scene.name}: its parameters (--set name=value; default, allowed range, meaning)")
    groups = [(cls, field_notes(cls)) for cls in params_cls.__mro__
              if isinstance(cls, type) and issubclass(cls, CoreParams) and cls is not SceneParams]
    declared = set()
    for cls, notes in groups:
        own = [name for name in notes if name in values and name not in declared]
        if not own:
            continue
        source = Path(inspect.getsourcefile(cls)).name if cls is params_cls else cls.__module__
        print(f"\n{'every scene' if cls is CoreParams else cls.__name__} ({source})")
        for name in own:
            declared.add(name)
            print(f"  {name:26s} {values[name]!s:14s} {notes[name]}")
    for effect in EFFECTS:
        if not effect.parameters:
            continue
        state = "on in this scene" if effect.name in on else "off in this scene"
        print(f"\neffect {effect.name} ({effect.__module__}): {state}")
        for q in effect.parameters:
            allowed = q.allowed() if q.type is not bool else "true or false"
            print(f"  {q.name:26s} {values.get(q.name, q.default)!s:14s} {allowed}: {q.help}")


def end_with_parent() -> None:
    """With ``TMPS_END_WITH_PARENT=<pid>`` (a sweep's points, started by process pid): SIGHUP to
    this process when that one dies (Linux's parent-death signal, which may come once for each of
    the parent's threads), so that a killed sweep or Dask worker leaves no run behind; the run then
    stops as SIGTERM makes it."""
    parent = os.environ.pop("TMPS_END_WITH_PARENT", "")  # not for this run's own children
    if not parent.isdigit() or not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(ctypes.c_int(1), ctypes.c_ulong(int(signal.SIGHUP)), ctypes.c_ulong(0),
                           ctypes.c_ulong(0), ctypes.c_ulong(0)) == 0  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if armed and os.getppid() != int(parent):  # the parent died before the signal was armed
        os.kill(os.getpid(), signal.SIGHUP)


def main(argv=None) -> int:
    requests = []  # SIGINT / SIGTERM from the start: the run then stops as soon as it can, its outputs whole
    try:
        with stop_requests(requests):
            end_with_parent()
            return _main(argv, requests)
    except KeyboardInterrupt as exc:  # a second signal: at once
        name = getattr(exc, "signal", "SIGINT")
        print(f"tmps: interrupted twice ({', '.join(requests + [name])}); the files written before are whole",
              file=sys.stderr)
        return EXIT_SIGNAL[name]


def _main(argv, requests: list) -> int:
    try:
        args = parser().parse_args(argv)
    except InputError as exc:
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.list:
        list_scenes()
        return 0
    if args.help_params and args.scene is not None:
        try:
            print_parameters(args.scene, args.assignments)
        except InputError as exc:
            print(f"tmps: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return 0
    if args.scene is None:
        print("tmps: error: give a scene (a packaged scene's name or a scene file; python -m tmps --list)", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from tmps.scene import load_scene

        for flag, value in (("--t-end", args.t_end), ("--checkpoint-every", args.checkpoint_every),
                            ("--vtk-every", args.vtk_every), ("--monitor-every", args.monitor_every)):
            if value is not None and not (value > 0 and value < float("inf")):
                raise InputError(f"{flag} {value}: must be a finite number > 0 s")
        typed = {} if args.t_end is None else {"t_end": args.t_end}
        scene = load_scene(args.scene, args.assignments, **typed)
        out_dir = args.out if args.out is not None else Path("renders") / scene.name
        check_out_dir(out_dir)
        if args.check and args.resume is not None:
            from tmps.output import checkpoint

            checkpoint.load(args.resume, scene, "f64" if args.fp64 else "f32")
    except InputError as exc:
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.check:
        print(f"tmps: {scene.name}: input checked, the run would start ({len(scene.particles)} particles, "
              f"t_end {scene.params.t_end:g} s, outputs in {out_dir}/)")
        return 0

    if requests:  # stopped while the input was checked: nothing has started
        print(f"tmps: {scene.name}: stopped by {requests[0]} before the run began", file=sys.stderr)
        return EXIT_SIGNAL[requests[0]]
    from tmps import runtime
    from tmps.runner import run_scene

    runtime.init(args.arch, args.fp64)
    if args.arch != "cpu" and runtime.serialize_light_loops():
        print(f"tmps: note: --arch {args.arch} is not available here; Taichi runs on {runtime.arch_name()}",
              file=sys.stderr)
    try:
        summary = run_scene(scene, out_dir, video=not args.no_video, progress=True,
                            checkpoint_every=args.checkpoint_every, resume=args.resume, vtk_every=args.vtk_every,
                            monitor_every=args.monitor_every, requests=requests)
    except InputError as exc:  # a checkpoint that does not fit
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OutputError as exc:  # summary.json itself could not be written
        print(f"tmps: error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT_FAILED
    print(f"tmps: {scene.name}: {summary['status']}; outputs in {out_dir}/")
    _print_summary(summary)
    if summary["status"].startswith("failed"):
        print(f"tmps: error: {summary['status'][len('failed: '):]}", file=sys.stderr)
        return EXIT_OUTPUT_FAILED
    if summary["status"] == "interrupted":
        return EXIT_SIGNAL.get(summary.get("signal") or "SIGINT", EXIT_INTERRUPTED)
    if summary["status"].startswith("stopped"):
        return EXIT_STOPPED
    return 0
