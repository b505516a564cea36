"""``resources.csv``: what a long run costs as it goes. At the start, after the first 200 steps (the
kernels compiled) and then every ``every`` seconds of wall time, the
process's resident memory now (and its peak) and the ns per particle-step of the interval since the
last record, so that growing memory or a slowing step shows while the run is still going; the file
is rewritten (atomically) at each record, so a run that is killed keeps what it measured.
"""
import os
from pathlib import Path
import time

from tmps import runtime
from tmps.output.files import write_records

CHECK_STEPS = 200  # the callback looks at the clock this often


def resident_mib() -> float:
    """Resident memory of this process now [MiB] (Linux: /proc/self/statm; elsewhere the peak)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return runtime.peak_rss_mib()


class ResourceLog:
    """A callback of the simulation loop (every CHECK_STEPS steps; records every ``every`` s of wall
    time). ``finish`` gives the first and last records and the growth of memory between them."""

    def __init__(self, out_dir: Path, every: float):
        self.path, self.every = Path(out_dir) / "resources.csv", float(every)
        self.rows, self.files = [], []

    def initialize(self, sim) -> None:
        self.t0 = self.last = time.perf_counter()
        self.last_steps = sim.solver.fluid_particle_steps
        self.record(sim, self.t0)

    def record(self, sim, now: float) -> None:
        steps = sim.solver.fluid_particle_steps
        interval = steps - self.last_steps
        self.rows.append({"wall_s": now - self.t0, "simulated_s": sim.solver.time, "steps": sim.solver.steps,
                          "resident_MiB": resident_mib(), "peak_MiB": runtime.peak_rss_mib(),
                          "ns_per_particle_step": 1e9 * (now - self.last) / interval if interval else None})
        self.last, self.last_steps = now, steps
        write_records(self.path, self.rows, ".6g")
        self.files = [self.path.name]

    def __call__(self, sim) -> None:
        now = time.perf_counter()
        if (len(self.rows) == 1 and sim.solver.steps > 0) or (len(self.rows) > 1 and now - self.last >= self.every):
            self.record(sim, now)  # the first after the start: warm, the kernels compiled

    def finish(self, sim) -> dict:
        """The first and last records of the warm run (from the first check, the kernels compiled,
        to the last record of the loop), and the memory after the outputs were made (the probes'
        finish hooks run before this one)."""
        if not self.rows:  # the run ended before it began
            return {}
        loop = self.rows[1:] or self.rows
        if sim.solver.steps != self.rows[-1]["steps"]:
            self.record(sim, time.perf_counter())
        timed = [r for r in loop[1:] if r["ns_per_particle_step"] is not None]
        first, last = loop[0], loop[-1]
        return {"resources": {
            "every_s": self.every, "records": len(self.rows),
            "resident_MiB_first": first["resident_MiB"], "resident_MiB_last": last["resident_MiB"],
            "resident_growth_percent": 100 * (last["resident_MiB"] / first["resident_MiB"] - 1),
            "resident_MiB_after_outputs": resident_mib(),
            "ns_per_particle_step_first": timed[0]["ns_per_particle_step"] if timed else None,
            "ns_per_particle_step_last": timed[-1]["ns_per_particle_step"] if timed else None}}
