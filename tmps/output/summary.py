"""``summary.json``: what a run was (the scene's parameters, the lattice, arch and precision), how it
went (status, steps, simulated and wall time, ns per particle-step, peak memory, the particle
ledger) and what it measured (the figures of the diagnostics, the effects, the probes and the
outputs), written atomically once the run's callbacks have finished."""
from pathlib import Path

from tmps import runtime
from tmps.output.files import write_json

PARTICLE_STEP_COUNTS = ("the live fluid particles of each step, summed over the steps of this run; wall time includes "
                        "diagnostics, probes and video")


class RunRecord:
    """A callback of the simulation loop (initialize only: the counts at the start); ``write``
    assembles and writes the summary from the finished callbacks' figures."""

    def __init__(self, scene):
        self.scene = scene

    def initialize(self, sim) -> None:
        self.counts_start = sim.solver.counts()
        self.particle_steps_start = sim.solver.fluid_particle_steps

    def write(self, sim, finished: dict, resume=None) -> dict:
        solver = sim.solver
        particle_steps = solver.fluid_particle_steps - self.particle_steps_start
        effect_figures = {}
        for rt in solver.runtimes:
            effect_figures.update(rt.figures())
        summary = {
            **self.scene.describe(),
            "status": sim.status,
            "interrupted": sim.status == "interrupted",
            "signal": sim.signal,
            "output_errors": sim.errors,
            "resumed_from": str(resume) if resume else None,
            "stop_details": sim.stop_details,
            "arch": runtime.arch_name(),
            "precision": runtime.precision(),
            "lattice": {"n0": solver.physics.n0, "n0_grad": solver.physics.n0_grad, "lambda0": solver.physics.lambda0},
            "particles_initial": self.counts_start,
            "particles_final": solver.counts(),
            "ledger": solver.ledger(),
            "steps": solver.steps,
            "simulated_time_s": solver.time,
            "wall_time_s": sim.wall_time,
            "ns_per_particle_step": 1e9 * sim.wall_time / particle_steps if particle_steps else None,
            "particle_steps_per_s": particle_steps / sim.wall_time if particle_steps and sim.wall_time > 0 else None,
            "particle_steps": particle_steps,
            "particle_step_counts": PARTICLE_STEP_COUNTS,
            "neighbour_lists": {"skin_over_l0": solver.grid.skin / solver.physics.l0, "builds": solver.grid.builds,
                                "width": solver.grid.lists.width, "growths": solver.grid.growths},
            "peak_memory_MiB": runtime.peak_rss_mib(),
            **finished[None],
            **effect_figures,
            "video_frames": finished[None].get("video_frames", 0),
            "probes": finished.get("probes", {}),
            "outputs": finished["files"] + ["summary.json"],
        }
        write_json(Path(sim.out_dir) / "summary.json", summary)
        return summary
