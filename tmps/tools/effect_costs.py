"""The time per step of each effect, measured by switching it off and on.

    python -m tmps.tools.effect_costs [--l0 0.005] [--steps 2000] [--warmup 100] [--rounds 3] [--out DIR]

The scene is the plunging-jet flume (scenes/plunging.py) from its start. The reference is the
solver with the scene's own effects (gravity, viscosity, inflow, outflow) and the blow-up checks,
without probes or video. Each variant changes one thing: viscosity or inflow and outflow off
(their cost is the reference's time less the variant's), collision, the time-step guard, the
pressure smoothing, SPS turbulence, the extrapolated wall pressure, the second free-surface test,
the flume's probes, the video or ParaView snapshots on, or the same flume with an apron of blocks
on its bed (scenes/bed_protection.py, the rigid bodies; its blocks are held at the start) (the
variant's time less the reference's).
Each measurement is a fresh process that steps ``warmup`` steps (kernels compile), then times
``steps`` steps; the variants take turns for ``rounds`` rounds, so that the machine's drift spreads
over all of them, and the medians are compared. A busy machine only ever slows a round, so the
table also compares each variant's fastest round with the reference's. A variant whose run blows up
after at least half of its timed steps (the second free-surface test does in this flume, within
0.2-0.3 s of its start) is timed over the steps before the blow-up check that stopped it, and the
table says so; any other stop is an error.
"""
import argparse
from dataclasses import dataclass, replace
import json
import math
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from tmps.effects import Inflow, Outflow
from tmps.output.files import write_json, write_text
from tmps.scene import SCENES_DIR


@dataclass(frozen=True)
class Variant:
    name: str
    effect: str  # what the difference from the reference measures
    sets: tuple = ()
    sign: int = 1  # +1: the variant adds the effect; -1: the variant removes it
    no_inflow: bool = False
    probes: bool = False
    video: bool = False
    vtk_every: float = None  # ParaView snapshots every this many simulated seconds
    scene: str = "plunging.py"  # the variant's scene file in scenes/


REFERENCE = Variant("reference", "solver with gravity, viscosity, inflow, outflow and blow-up checks", sign=0)
VARIANTS = (
    REFERENCE,
    Variant("no viscosity", "viscosity, eq. (4)", ("viscosity=false",), sign=-1),
    Variant("no inflow/outflow", "inflow and outflow", no_inflow=True, sign=-1),
    Variant("collision", "collision model", ("collision=true",)),
    Variant("time-step guard", "time-step guard (adapt)", ("time_step_guard=adapt",)),
    Variant("pressure smoothing", "pressure smoothing after (9)", ("pressure_smoothing=true",)),
    Variant("turbulence", "SPS turbulence (Smagorinsky eddy viscosity)", ("turbulence=true",)),
    Variant("wall pressure", "wall pressure extrapolated from the water", ("extrapolated_wall_pressure=true",)),
    Variant("surface test", "second free-surface test (neighbours' centroid)", ("surface_test=true",)),
    Variant("local-minimum gradient", "the pressure gradient relative to the local minimum (Koshizuka & Oka 1996)",
            ("pressure_gradient=local_minimum",)),
    Variant("particle shifting", "particle shifting (Lind et al. 2012)", ("particle_shifting=true",)),
    Variant("hydrostatic reference", "the pressure gradient about the local hydrostatic pressure (P - R in the pairs)",
            ("pressure_gradient=hydrostatic_reference",)),
    Variant("probes", "flume probes (profile, velocity field, discharges, controller)", probes=True),
    Variant("video", "rendering and H.264 encoding, 20 frames per simulated second", video=True),
    Variant("vtk", "ParaView snapshots (.vtu) every 0.05 simulated seconds", vtk_every=0.05),
    Variant("apron", "an apron of 15 rigid blocks (scenes/bed_protection.py): the bodies, their contact and joints",
            scene="bed_protection.py"),
    Variant("apron, surface pressure", "the apron's blocks moved by their surface pressure, not (3)'s reactions",
            ("body_pressure=surface",), scene="bed_protection.py"),
    Variant("apron with the hydrostatic reference", "the apron with the hydrostatic reference and the film drained",
            ("pressure_gradient=hydrostatic_reference", "body_film=drain"), scene="bed_protection.py"),
)


def measure(variant: Variant, l0: float, steps: int, warmup: int, arch: str = "cpu") -> dict:
    """Step the flume variant in this process; returns seconds per step over the timed steps."""
    import taichi as ti

    from tmps import runtime
    from tmps.runner import Assembly
    from tmps.scene import load_scene

    scene = load_scene(SCENES_DIR / variant.scene, (f"l0={l0}",) + variant.sets)
    if variant.no_inflow:  # the inflow zone's particles stay where they are, as a wall would
        scene = replace(scene, effects=tuple(e for e in scene.effects if not isinstance(e, (Inflow, Outflow))))
    if not variant.probes:
        scene = replace(scene, probes=())
    runtime.init(arch)
    with tempfile.TemporaryDirectory() as tmp:
        run = Assembly(scene, Path(tmp), video=variant.video, vtk_every=variant.vtk_every)
        sim, solver = run.sim, run.solver
        sim.t_end = warmup * solver.dt
        sim.run()
        ti.sync()
        fluid = solver.counts()["fluid"]
        start_steps, t0 = solver.steps, time.perf_counter()
        sim.t_end = solver.time + steps * solver.dt
        status = sim.run()
        ti.sync()
        elapsed = time.perf_counter() - t0
        sim.finish()
    timed = solver.steps - start_steps
    return {"variant": variant.name, "status": status, "steps": timed, "fluid": fluid,
            "s_per_step": elapsed / max(timed, 1)}


def measure_all(l0: float, steps: int, warmup: int, rounds: int, arch: str = "cpu", log=print, only=None) -> dict:
    """Rounds of fresh processes, one per variant (``only``: the reference and those named);
    returns per-variant medians and the costs."""
    variants = [v for v in VARIANTS if v is REFERENCE or not only or v.name in only]
    times = {v.name: [] for v in variants}
    blow_ups = {v.name: [] for v in variants}  # the step each round's blow-up was found at
    fluid = {}
    for r in range(rounds):
        for v in variants:
            cmd = [sys.executable, "-m", "tmps.tools.effect_costs", "--variant", v.name, "--l0", str(l0),
                   "--steps", str(steps), "--warmup", str(warmup), "--arch", arch]
            done = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
            if done.returncode != 0:
                raise RuntimeError(f"effect cost variant {v.name!r} failed:\n{done.stderr[-2000:]}")
            row = json.loads(done.stdout.strip().splitlines()[-1])
            complete = row["status"].startswith("finished") and row["steps"] >= steps
            blew_up = row["status"].startswith("stopped: blow-up") and row["steps"] >= steps // 2
            if not (complete or blew_up):
                raise RuntimeError(f"effect cost variant {v.name!r} did not step through: {row}")
            if blew_up:
                blow_ups[v.name].append(warmup + row["steps"])
            times[v.name].append(row["s_per_step"])
            fluid[v.name] = row["fluid"]
            log(f"  effect costs round {r + 1}/{rounds}: {v.name:18s} {1e3 * row['s_per_step']:.3f} ms per step")
    median = {name: statistics.median(values) for name, values in times.items()}
    fastest = {name: min(values) for name, values in times.items()}  # the least disturbed round
    ref, ref_fastest = median[REFERENCE.name], fastest[REFERENCE.name]
    costs = []
    for v in variants[1:]:
        cost = v.sign * (median[v.name] - ref)
        cost_fastest = v.sign * (fastest[v.name] - ref_fastest)
        costs.append({"effect": v.effect, "variant": v.name, "ms_per_step_variant": 1e3 * median[v.name],
                      "ms_per_step_reference": 1e3 * ref, "cost_ms_per_step": 1e3 * cost,
                      "cost_fraction_of_reference": cost / ref,
                      "cost_fraction_fastest_rounds": cost_fastest / ref_fastest, "runs": times[v.name],
                      "blew_up_at_steps": blow_ups[v.name]})
    return {"scene": "plunging.py", "l0": l0, "steps_timed": steps, "warmup_steps": warmup, "rounds": rounds,
            "fluid_particles": fluid[REFERENCE.name], "reference_ms_per_step": 1e3 * ref,
            "reference_runs": times[REFERENCE.name], "costs": costs}


def table(result: dict) -> str:
    lines = [f"Flume (scenes/plunging.py) at l0 = {1e3 * result['l0']:g} mm, {result['fluid_particles']} fluid "
             f"particles at the start; {result['steps_timed']} steps timed after {result['warmup_steps']}, "
             f"median of {result['rounds']} rounds. Reference: {REFERENCE.effect}, "
             f"{result['reference_ms_per_step']:.3f} ms per step.", "",
             "| effect | measured as | ms per step with it | without it | cost [ms per step] | cost / reference | "
             "the same from each one's fastest round |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for c in result["costs"]:
        v = next(v for v in VARIANTS if v.name == c["variant"])
        on, off = (c["ms_per_step_reference"], c["ms_per_step_variant"]) if v.sign < 0 else \
            (c["ms_per_step_variant"], c["ms_per_step_reference"])
        how = "switched off" if v.sign < 0 else "switched on"
        fastest = c.get("cost_fraction_fastest_rounds")
        blown = c.get("blew_up_at_steps")
        effect = c["effect"] if not blown else (
            f"{c['effect']} (blew up at step {', '.join(map(str, blown))} in {len(blown)} of {result['rounds']} "
            f"rounds: timed over the steps before)")
        lines.append(f"| {effect} | {how} | {on:.3f} | {off:.3f} | {c['cost_ms_per_step']:+.3f} | "
                     f"{100 * c['cost_fraction_of_reference']:+.1f}% | "
                     f"{'—' if fastest is None else f'{100 * fastest:+.1f}%'} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.effect_costs", description=__doc__.splitlines()[0])
    ap.add_argument("--l0", type=float, default=0.005)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--arch", choices=["cpu", "cuda", "vulkan"], default="cpu")
    ap.add_argument("--variant", choices=[v.name for v in VARIANTS], default=None,
                    help="measure one variant in this process and print it as JSON")
    ap.add_argument("--only", default="", help="measure only these variants (comma-separated names) beside the reference")
    ap.add_argument("--out", type=Path, default=None, help="also write effect_costs.json and .md there")
    args = ap.parse_args(argv)
    for name, value, low in (("--l0", args.l0, 0.0), ("--steps", args.steps, 0), ("--rounds", args.rounds, 0)):
        if not (math.isfinite(value) and value > low):
            ap.error(f"{name} {value}: must be a finite number > {low}")
    if args.warmup < 1:
        ap.error(f"--warmup {args.warmup}: must be >= 1")
    from tmps.errors import InputError
    from tmps.scene import load_scene

    try:  # the flume must accept this l0 before any process starts
        load_scene(SCENES_DIR / "plunging.py", (f"l0={args.l0}",))
    except InputError as exc:
        ap.error(f"--l0 {args.l0}: the flume refuses it: {exc}")
    if args.variant is not None:
        variant = next(v for v in VARIANTS if v.name == args.variant)
        print(json.dumps(measure(variant, args.l0, args.steps, args.warmup, args.arch)))
        return 0
    only = [name.strip() for name in args.only.split(",") if name.strip()]
    unknown = sorted(set(only) - {v.name for v in VARIANTS})
    if unknown:
        ap.error(f"--only {args.only}: unknown variants {unknown}; choose among {[v.name for v in VARIANTS[1:]]}")
    result = measure_all(args.l0, args.steps, args.warmup, args.rounds, args.arch, only=only)
    print(table(result))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_json(args.out / "effect_costs.json", result)
        write_text(args.out / "effect_costs.md", table(result) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
