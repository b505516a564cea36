"""Run a scene: the solver and the simulation loop with the run's callbacks (diagnostics, the
time-step guard's verdict, the probes, the outputs), then the summary."""
import sys
import time
from dataclasses import replace
from pathlib import Path

from tmps import runtime
from tmps.diagnostics import DIAGNOSTIC_STEPS, Diagnostics
from tmps.effects.bodies import RigidBodies
from tmps.output import checkpoint
from tmps.output.files import remove_partials
from tmps.output.resources import CHECK_STEPS, ResourceLog
from tmps.output.summary import RunRecord
from tmps.output.video import VideoOutput
from tmps.output.vtk import VtkWriter
from tmps.render import Renderer
from tmps.simulation import Simulation, StepInterval, TimeInterval, stop_requests
from tmps.solver import Solver


class Progress:
    """Simulated time, steps per second, time left and the phase of a probe that has one (the
    flume's spin-up, settling, averaging): on a terminal one self-overwriting line, else (a log, a
    notebook) one line after the first steps (their wall time is mostly the kernels' compilation), then
    one every ``LOG_EVERY`` seconds of wall time, so that a long run is never silent."""

    LOG_EVERY = 30.0

    def __init__(self, stream=sys.stderr, terminal: bool = True, probes=()):
        self.stream, self.terminal = stream, terminal
        self.every = 0.5 if terminal else self.LOG_EVERY
        self.phased = [p for p in probes if hasattr(p, "phase")]

    def initialize(self, sim) -> None:
        self.t0, self.first_step = time.perf_counter(), sim.solver.steps
        self.announced = False
        self.last = self.t0 if not self.terminal else 0.0

    def __call__(self, sim):
        now = time.perf_counter()
        if not self.terminal and not self.announced and sim.solver.steps > self.first_step:
            self.announced = True
            self.stream.write(f"t = {sim.solver.time:.4f} / {sim.t_end:.4f} s | the first steps after {now - self.t0:.1f} s"
                              " (mostly compiling the kernels)\n")
            self.stream.flush()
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

    def finish(self, sim) -> dict:
        if self.terminal:
            self.stream.write("\n")
        return {}


class Finish:
    """A callback with only a finish hook: ``func(solver)`` after the last step."""

    def __init__(self, func):
        self.func = func

    def finish(self, sim) -> dict:
        self.func(sim.solver)
        return {}


class Assembly:
    """A scene's solver and simulation loop with the callbacks of a run, in the order they run at a
    step and their finish hooks run: the diagnostics, the time-step guard's verdict (with a
    TimeStepGuard effect), the probes, with ``vtk_every`` the ParaView snapshots, with ``video`` the
    frames, the checkpoints (last, so that a checkpoint holds a step whose callbacks all ran), with
    ``progress`` the progress line. ``run_scene`` and the tools that time the step build it."""

    def __init__(self, scene, out_dir: Path, video: bool = True, restored=None, vtk_every: float = None,
                 checkpoint_every: float = None, progress=None, monitor_every: float = None, video_name: str = None):
        p = scene.params
        bodies = scene.effect(RigidBodies)
        renderer = (Renderer(scene.view, p.frame_width, p.l0, p.speed_max,
                             bodies=bodies.particle_ids() if bodies else (0, 0)) if video else None)  # fields first
        self.solver = solver = Solver(scene)
        self.sim = sim = Simulation(solver, p.t_end, solids=scene.solids, out_dir=Path(out_dir))
        self.diagnostics = restored["diagnostics"] if restored else Diagnostics(scene.physics)
        self.record = RunRecord(scene)
        sim.add("record", None, self.record)
        sim.add("diagnostics", StepInterval(DIAGNOSTIC_STEPS), self.diagnostics)
        guard = solver.guard  # its verdict is read every step with "stop", with the diagnostics with "adapt"
        if guard is not None:
            sim.add("time step guard", StepInterval(DIAGNOSTIC_STEPS if guard.adapt else 1), guard.check)
        for k, probe in enumerate(scene.probes):
            sim.add(f"probe {k}", TimeInterval(probe.interval), probe, section="probes")

        vtk = VtkWriter(out_dir, vtk_every, bodies=bodies) if vtk_every else None
        if vtk is not None and restored and restored.get("vtk"):
            vtk.restore(restored["vtk"])  # the series goes on, numbered after the snapshots before

        def state_of_callbacks():
            return {"probes": scene.probes, "diagnostics": self.diagnostics, "schedules": sim.schedules(),
                    "solids": sim.solids, "vtk": vtk.state() if vtk is not None else None}

        if vtk is not None:
            sim.add("vtk", TimeInterval(vtk_every), vtk)
        if renderer is not None:
            sim.add("frames", TimeInterval(1.0 / p.fps), VideoOutput(renderer, out_dir, video_name or scene.name, p.fps))
        # last of those that write or measure: a checkpoint holds a step whose callbacks have all run
        self.checkpoints = checkpoint.Checkpoints(out_dir, scene, runtime.precision(), checkpoint_every,
                                                  state_of_callbacks, self.diagnostics)
        sim.add("checkpoint", TimeInterval(checkpoint_every) if checkpoint_every else None, self.checkpoints)
        if monitor_every:
            sim.add("resources", StepInterval(CHECK_STEPS), ResourceLog(out_dir, monitor_every))
        if progress is not None:
            sim.add("progress", StepInterval(10), progress)


def run_scene(scene, out_dir: Path, video: bool = True, progress: bool = False, checkpoint_every: float = None,
              resume: Path = None, progress_stream=sys.stderr, on_finish=None, vtk_every: float = None,
              monitor_every: float = None, requests: list = None) -> dict:
    """Run ``scene`` to its t_end, writing video, probe files and summary.json into ``out_dir``.

    ``on_finish(solver)``, if given, sees the solver after the last step (the API copies the
    particles there). ``checkpoint_every`` (simulated seconds) writes ``checkpoint.npz`` on that schedule and at the
    end; ``resume`` continues from a checkpoint of the same scene and parameters. A run that blows
    up writes the last state that passed the checks as ``last_good.npz``. ``monitor_every`` (wall
    seconds) records memory and speed as the run goes (``resources.csv``). A resumed run's video is
    ``<scene>_from_<t>s.mp4``, from where it resumed, beside the earlier run's. ``requests``: the
    list of stop signals that a caller's ``stop_requests`` fills (the command line's, from its
    start); without it the run keeps its own.
    """
    out_dir = Path(out_dir)
    restored = None
    if resume is not None:
        restored = checkpoint.load(resume, scene, runtime.precision())  # before anything is written
        scene = replace(scene, probes=restored[1]["probes"])
    requests = [] if requests is None else requests  # a stop signal: the run stops after its step (or before its first)
    with stop_requests(requests):  # a caller's handlers again, if it set them (the same list)
        out_dir.mkdir(parents=True, exist_ok=True)
        remove_partials(out_dir)  # what a killed run left half-written
        bar = Progress(progress_stream, terminal=progress_stream.isatty(), probes=scene.probes) if progress else None
        resumed_at = float(restored[0].counters["time"]) if restored else 0.0
        run = Assembly(scene, out_dir, video, restored[1] if restored else None, vtk_every=vtk_every,
                       checkpoint_every=checkpoint_every, progress=bar, monitor_every=monitor_every,
                       video_name=f"{scene.name}_from_{resumed_at:.6g}s" if resumed_at > 0 else None)
        if on_finish is not None:
            run.sim.add("on finish", None, Finish(on_finish))
        if restored:
            run.solver.take_state(restored[0])
            run.sim.restore_schedules(restored[1]["schedules"])
            run.sim.solids = restored[1]["solids"]
        try:
            run.sim.run(requests)
        finally:
            finished = run.sim.finish()
        return run.record.write(run.sim, finished, resume)  # an OutputError if summary.json cannot be written
