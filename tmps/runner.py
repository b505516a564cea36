"""Run a scene: solver, simulation loop, scheduled diagnostics, probes, video, and the summary."""
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from tmps import checkpoint, runtime
from tmps.diagnostics import DIAGNOSTIC_STEPS, Diagnostics
from tmps.files import atomic_path
from tmps.render import Renderer, VideoWriter
from tmps.simulation import Simulation, StepInterval, TimeInterval
from tmps.solver import Solver
from tmps.vtk import VtkWriter


def write_json(path: Path, data: dict) -> None:
    """Atomic: written to a temporary file, then renamed."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")


class Progress:
    """Simulated time, steps per second, time left and the phase of a probe that has one (the
    flume's spin-up, settling, averaging): on a terminal one self-overwriting line, else (a log, a
    notebook) one line every ``LOG_EVERY`` seconds of wall time, so that a long run is never silent."""

    LOG_EVERY = 30.0

    def __init__(self, stream=sys.stderr, terminal: bool = True, probes=()):
        self.stream, self.terminal = stream, terminal
        self.every = 0.5 if terminal else self.LOG_EVERY
        self.phased = [p for p in probes if hasattr(p, "phase")]
        self.t0 = time.perf_counter()
        self.last = self.t0 if not terminal else 0.0
        self.first_step = None

    def __call__(self, sim):
        now = time.perf_counter()
        if self.first_step is None:
            self.first_step = sim.solver.steps
        if now - self.last < self.every and not (self.terminal and sim.done()):
            return
        self.last = now
        rate = (sim.solver.steps - self.first_step) / max(now - self.t0, 1e-9)
        left = (sim.total_steps - sim.solver.steps) / rate if rate > 0 else float("nan")
        phase = "".join(f" | {p.phase}" for p in self.phased)
        line = (f" t = {sim.solver.time:8.4f} / {sim.t_end:.4f} s | {rate:7.0f} steps/s | at most {left:6.0f} s left"
                f"{phase} ")
        self.stream.write(f"\r{line}" if self.terminal else f"{line.strip()}\n")
        self.stream.flush()

    def close(self):
        if self.terminal:
            self.stream.write("\n")


class Snapshots:
    """Shares one host copy of the particles among the probes due at the same step."""

    def __init__(self, state):
        self.state, self.step, self.data = state, -1, None

    def get(self, step):
        if step != self.step:
            self.step, self.data = step, self.state.snapshot()
        return self.data


class Assembly:
    """A scene's solver and simulation loop with the callbacks a run has: diagnostics, the time-step
    guard's verdict (with a TimeStepGuard effect), the probes, with ``vtk_every`` the ParaView
    snapshots and with ``video`` the frames."""

    def __init__(self, scene, out_dir: Path, video: bool = True, restored=None, vtk_every: float = None):
        p = scene.params
        self.renderer = Renderer(scene.view, p.frame_width, p.l0, p.speed_max) if video else None  # fields first
        self.solver = solver = Solver(scene)
        self.sim = sim = Simulation(solver, p.t_end, solids=scene.solids)
        self.diagnostics = restored["diagnostics"] if restored else Diagnostics(scene.physics)
        snapshots = Snapshots(solver.state)
        sim.add("diagnostics", StepInterval(DIAGNOSTIC_STEPS),
                lambda s: self.diagnostics(s, snapshots.get(s.solver.steps)))
        guard = solver.guard  # its verdict is read every step with "stop", with the diagnostics with "adapt"
        if guard is not None:
            sim.add("time step guard", StepInterval(DIAGNOSTIC_STEPS if guard.adapt else 1), guard.check)
        for k, probe in enumerate(scene.probes):
            sim.add(f"probe {k}", TimeInterval(probe.interval),
                    lambda s, probe=probe: probe.sample(s, snapshots.get(s.solver.steps)))
        self.vtk = None
        if vtk_every:
            self.vtk = VtkWriter(out_dir, vtk_every)
            self.vtk.initialize()
            sim.add("vtk", TimeInterval(vtk_every), lambda s: self.vtk(s, snapshots.get(s.solver.steps)))
        self.writer, self.last_frame = None, None
        if self.renderer is not None:
            self.writer = VideoWriter(Path(out_dir) / f"{scene.name}.mp4", p.fps)
            sim.add("frames", TimeInterval(1.0 / p.fps), self.write_frame)

    def write_frame(self, sim) -> None:
        self.last_frame = self.renderer.frame(sim.solver.state, sim.solver.time)
        self.writer.write(self.last_frame)


def run_scene(scene, out_dir: Path, video: bool = True, progress: bool = False, checkpoint_every: float = None,
              resume: Path = None, progress_stream=sys.stderr, on_finish=None, vtk_every: float = None) -> dict:
    """Run ``scene`` to its t_end, writing video, probe files and summary.json into ``out_dir``.

    ``on_finish(solver)``, if given, sees the solver after the last step (the API copies the
    particles there). ``checkpoint_every`` (simulated seconds) writes ``checkpoint.npz`` on that schedule and at the
    end; ``resume`` continues from a checkpoint of the same scene and parameters. A run that blows
    up writes the last state that passed the checks as ``last_good.npz``.
    """
    out_dir = Path(out_dir)
    precision = runtime.precision()
    restored = None
    if resume is not None:
        restored = checkpoint.load(resume, scene, precision)  # before anything is written
        scene = replace(scene, probes=restored[1]["probes"])
    out_dir.mkdir(parents=True, exist_ok=True)
    run = Assembly(scene, out_dir, video, restored[1] if restored else None, vtk_every=vtk_every)
    solver, sim, diagnostics, writer = run.solver, run.sim, run.diagnostics, run.writer

    def state_of_callbacks():
        return {"probes": scene.probes, "diagnostics": diagnostics, "schedules": sim.schedules(),
                "solids": sim.solids}

    def save_checkpoint(s, name="checkpoint.npz", state=None):
        checkpoint.save(out_dir / name, scene, precision, state or s.solver.export_state(), state_of_callbacks())

    if checkpoint_every:
        sim.add("checkpoint", TimeInterval(checkpoint_every), lambda s: s.solver.steps and save_checkpoint(s))
    bar = Progress(progress_stream, terminal=progress_stream.isatty(), probes=scene.probes) if progress else None
    if bar:
        sim.add("progress", StepInterval(10), bar)
    if restored:
        solver.import_state(restored[0])
        sim.restore_schedules(restored[1]["schedules"])
        sim.solids = restored[1]["solids"]

    counts_start = solver.counts()
    particle_steps_start = solver.fluid_particle_steps
    try:
        status = sim.run()
    finally:
        if bar:
            bar.close()
        if writer is not None:
            writer.close()
    if status.startswith("stopped: blow-up") and diagnostics.last_good is not None:
        save_checkpoint(sim, "last_good.npz", diagnostics.last_good)
    elif checkpoint_every and status != "interrupted":
        save_checkpoint(sim)
    outputs = [name for name in ("checkpoint.npz", "last_good.npz") if (out_dir / name).exists()]
    vtk_figures = run.vtk.finish() if run.vtk is not None else {}
    if vtk_figures.get("vtk_series"):
        outputs.append(vtk_figures["vtk_series"])
    if writer is not None and writer.frames:
        outputs.append(writer.path.name)
        from PIL import Image

        with atomic_path(out_dir / f"{scene.name}.png") as tmp:
            Image.fromarray(run.last_frame).save(tmp)
        outputs.append(f"{scene.name}.png")
    if on_finish is not None:
        on_finish(solver)
    figures = {}
    for probe in scene.probes:
        figures.update(probe.finish(out_dir))
    counts = solver.counts()
    steps = solver.steps
    particle_steps = solver.fluid_particle_steps - particle_steps_start
    effect_figures = {}
    for rt in solver.runtimes:
        effect_figures.update(rt.figures())
    summary = {
        **scene.describe(),
        "status": status,
        "interrupted": status == "interrupted",
        "resumed_from": str(resume) if resume else None,
        "stop_details": sim.stop_details,
        "arch": runtime.arch_name(),
        "precision": runtime.precision(),
        "lattice": {"n0": solver.physics.n0, "n0_grad": solver.physics.n0_grad, "lambda0": solver.physics.lambda0},
        "particles_initial": counts_start,
        "particles_final": counts,
        "ledger": solver.ledger(),
        "steps": steps,
        "simulated_time_s": solver.time,
        "wall_time_s": sim.wall_time,
        "ns_per_particle_step": 1e9 * sim.wall_time / particle_steps if particle_steps else None,
        "particle_steps_per_s": particle_steps / sim.wall_time if particle_steps and sim.wall_time > 0 else None,
        "particle_steps": particle_steps,
        "particle_step_counts": "the live fluid particles of each step, summed over the steps of this run; wall "
                                "time includes diagnostics, probes and video",
        "neighbour_lists": {"skin_over_l0": solver.grid.skin / solver.physics.l0, "builds": solver.grid.builds,
                            "width": solver.grid.lists.width, "growths": solver.grid.growths},
        "peak_memory_MiB": runtime.peak_rss_mib(),
        **diagnostics.figures(),
        **effect_figures,
        **vtk_figures,
        "video_frames": writer.frames if writer is not None else 0,
        "probes": figures,
        "outputs": outputs + ["summary.json"],
    }
    write_json(out_dir / "summary.json", summary)
    return summary
