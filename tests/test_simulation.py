"""The simulation loop's callbacks: initialize once before the first step, on their schedule in
between, finish once after the last step with the run's status; one shared snapshot per step;
figures gathered by section; files named by the callbacks."""
from tmps.simulation import Simulation, StepInterval, StopSimulation, TimeInterval


class CountingSolver:
    """Stands in for the solver: time advances by dt per step; a snapshot counts its copies."""

    def __init__(self, dt=0.01):
        self.dt = self.dt_max = dt
        self.steps, self.time, self.copies = 0, 0.0, 0
        self.state = self

    def step(self):
        self.steps += 1
        self.time += self.dt

    def snapshot(self):
        self.copies += 1
        return {"step": self.steps}


class Recorder:
    def __init__(self, log, name, stop_at=None):
        self.log, self.name, self.stop_at, self.seen = log, name, stop_at, []
        self.files = [f"{name}.csv"]

    def initialize(self, sim):
        self.log.append((self.name, "initialize", sim.solver.steps))

    def __call__(self, sim):
        self.seen.append(sim.snapshot()["step"])
        if self.stop_at is not None and sim.solver.steps >= self.stop_at:
            raise StopSimulation("enough", finished=True)

    def finish(self, sim):
        self.log.append((self.name, "finish", sim.status))
        return {f"{self.name}_samples": len(self.seen)}


def test_hooks_run_once_in_order_and_share_a_snapshot():
    log = []
    solver = CountingSolver()
    sim = Simulation(solver, t_end=0.1)
    a, b = Recorder(log, "a"), Recorder(log, "b")
    sim.add("a", StepInterval(2), a)
    sim.add("b", TimeInterval(0.05), b, section="probes")
    sim.add("hooks only", None, Recorder(log, "c"))
    sim.run()
    sim.run()  # a second call (the tools' warm-up, then the timed part) does not initialize again
    finished = sim.finish()
    assert [e for e in log if e[1] == "initialize"] == [("a", "initialize", 0), ("b", "initialize", 0),
                                                         ("c", "initialize", 0)]
    assert [e[0] for e in log if e[1] == "finish"] == ["a", "b", "c"]
    assert all(e[2] == "finished" for e in log if e[1] == "finish")
    assert a.seen == [0, 2, 4, 6, 8, 10] and b.seen == [0, 5, 10]
    assert solver.copies == len(set(a.seen) | set(b.seen))  # one copy per step, whoever asks
    assert finished[None] == {"a_samples": 6, "c_samples": 0} and finished["probes"] == {"b_samples": 3}
    assert finished["files"] == ["a.csv", "b.csv", "c.csv"]


def test_finish_sees_a_stopped_run():
    log = []
    sim = Simulation(CountingSolver(), t_end=1.0)
    sim.add("stopper", StepInterval(1), Recorder(log, "s", stop_at=7))
    status = sim.run()
    sim.finish()
    assert status == "finished: enough" and sim.solver.steps == 7
    assert log[-1] == ("s", "finish", "finished: enough")
