"""The simulation loop: step the solver, call scheduled callbacks, stop at t_end or on request.

Schedules follow simulated time (``TimeInterval``) or step counts (``StepInterval``). A callback
may raise ``StopSimulation`` to end the run early with a reason.

Between two steps at which some callback may be due the loop runs the solver without looking at
the time: each schedule says how many steps must pass before it can be due (``steps_until``),
knowing that no step is longer than the scene's dt. The callbacks run at exactly the steps they
would if they were asked after every step, and a time step held on the device (a time-step guard)
is read only there.

A callback is a function of the simulation, or an object (a probe, an output writer, the
diagnostics) that may also have ``initialize(sim)``, called once before the first step of the run,
and ``finish(sim) -> dict``, called by ``Simulation.finish`` after the last step with the run's
status set; the dicts are the figures of the summary (a ``section`` keeps a callback's figures
under its own key, as the probes' under "probes"), and a callback's ``files`` names what it wrote.
All callbacks due at one step share one host copy of the particles: ``sim.snapshot()``.

A stop asked by a signal (Ctrl-C's SIGINT, SIGTERM from a batch scheduler or a Dask nanny, SIGHUP
when the terminal or the process that started the run goes) ends the run after the current step
and its callbacks; ``sim.signal`` names it. An output that cannot be written (``OutputError``: a
full disk) ends the run as ``failed: <the message>``; the finish hooks still run, each on its own,
so that one failing output does not lose the others.
"""
from contextlib import contextmanager
import math
import signal
import threading
import time

from tmps import faults
from tmps.errors import OutputError, StopSimulation  # noqa: F401 (StopSimulation: the loop's, raised by callbacks)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
REPEATS_IGNORED = ("SIGHUP",)  # the parent-death signal (tmps.cli.end_with_parent) comes once per thread of the parent


class Interrupted(KeyboardInterrupt):
    """A second stop signal: the run ends at once; ``signal`` names it."""

    def __init__(self, signal_name: str = "SIGINT"):
        super().__init__(signal_name)
        self.signal = signal_name


@contextmanager
def stop_requests(requests: list):
    """While the block runs, SIGINT, SIGTERM and SIGHUP append their name to ``requests`` instead of
    ending the process; a second signal raises Interrupted at once (not a repeated SIGHUP). Only in
    the main thread (a signal handler can be set nowhere else); the previous handlers are restored
    after. Blocks nest: an inner one with the same list changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request(signum, frame):
        name = signal.Signals(signum).name
        if requests and name in REPEATS_IGNORED:
            return
        if requests:
            raise Interrupted(name)
        requests.append(name)

    previous = {sig: signal.signal(sig, request) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class StepInterval:
    def __init__(self, steps: int):
        self.steps = max(1, int(steps))

    def due(self, sim) -> bool:
        return sim.solver.steps % self.steps == 0

    def steps_until(self, sim) -> int:
        return self.steps - sim.solver.steps % self.steps


class TimeInterval:
    """Due at the first step on or after each multiple of ``interval`` in simulated time (t = 0 included)."""

    def __init__(self, interval: float):
        self.interval = float(interval)
        self.next = 0.0

    def due(self, sim) -> bool:
        # half a time step of slack keeps float round-off from skipping a multiple
        slack = 0.5 * sim.solver.dt
        if sim.solver.time + slack >= self.next:
            self.next = (math.floor((sim.solver.time + slack) / self.interval) + 1) * self.interval
            return True
        return False

    def steps_until(self, sim) -> int:
        return steps_until_time(sim, self.next)


STEP_SLACK = 1e-3  # in steps: round-off in the accumulated time never moves an event by this much
MOST_STEPS_UNCHECKED = 1000  # so that Ctrl-C is answered within this many steps


def steps_until_time(sim, t: float) -> int:
    """The fewest steps after which ``time + dt / 2 >= t`` can hold, as no step is longer than dt_max."""
    dt_max = sim.solver.dt_max
    return max(1, math.ceil((t - sim.solver.time) / dt_max - 0.5 - STEP_SLACK))

class Callback:
    def __init__(self, name, schedule, func, section=None):
        self.name, self.schedule, self.func, self.section = name, schedule, func, section

    def initialize(self, sim) -> None:
        hook = getattr(self.func, "initialize", None)
        if hook is not None:
            hook(sim)

    def finish(self, sim) -> dict:
        hook = getattr(self.func, "finish", None)
        return (hook(sim) or {}) if hook is not None else {}


class Simulation:
    def __init__(self, solver, t_end: float, solids=(), out_dir=None):
        self.solver = solver
        self.t_end = float(t_end)
        self.out_dir = out_dir  # where the callbacks write their files
        self.callbacks = []
        self.wall_time = 0.0
        self.status = "not started"
        self.stop_details = {}
        self.signal = None  # the signal that asked the run to stop (SIGINT, SIGTERM), if one did
        self.clean_stop = False  # True once the run ended after a step whose callbacks all ran (or were not due)
        self.errors = []  # the outputs that could not be written (OutputError messages)
        self.solids = list(solids)  # Boxes no fluid may enter; a moving structure updates its own
        self.initialized = False
        self._snapshot_step, self._snapshot = -1, None

    def add(self, name: str, schedule, func, section: str = None) -> None:
        """``schedule`` None: the callback has only its initialize and finish hooks."""
        self.callbacks.append(Callback(name, schedule, func, section))

    def snapshot(self) -> dict:
        """The live particles on the host, copied once per step for every callback that asks."""
        if self._snapshot_step != self.solver.steps:
            self._snapshot_step, self._snapshot = self.solver.steps, self.solver.state.snapshot()
        return self._snapshot

    def schedules(self) -> dict:
        return {cb.name: cb.schedule for cb in self.callbacks if cb.schedule is not None}

    def restore_schedules(self, schedules: dict) -> None:
        """The schedules of a checkpoint, for the callbacks this run has on a schedule."""
        for cb in self.callbacks:
            if cb.name in schedules and cb.schedule is not None:
                cb.schedule = schedules[cb.name]

    def _run_callbacks(self) -> None:
        for cb in self.callbacks:
            if cb.schedule is not None and cb.schedule.due(self):
                cb.func(self)

    def steps_to_next_check(self) -> int:
        """Steps the solver may take before a callback can be due or the run can end."""
        waits = [cb.schedule.steps_until(self) if hasattr(cb.schedule, "steps_until") else 1
                 for cb in self.callbacks if cb.schedule is not None]
        return min([MOST_STEPS_UNCHECKED, steps_until_time(self, self.t_end), *waits])

    def initialize(self) -> None:
        """The callbacks' initialize hooks, once (``run`` calls it)."""
        if not self.initialized:
            self.initialized = True
            for cb in self.callbacks:
                cb.initialize(self)

    def finish(self) -> dict:
        """The callbacks' finish hooks, in the order they were added. Returns the summary's figures:
        {section: {...}} with the top level under None, and "files", what the callbacks wrote."""
        out = {None: {}, "files": []}
        for cb in self.callbacks:
            try:
                figures = cb.finish(self)
            except OutputError as exc:
                self.fail(exc)
                continue
            out.setdefault(cb.section, {}).update(figures)
            out["files"] += list(getattr(cb.func, "files", ()))
        return out

    def fail(self, exc: OutputError) -> None:
        """An output could not be written: the run's status is failed, with the first such message."""
        self.errors.append(str(exc))
        if not self.status.startswith("failed"):
            self.status = f"failed: {exc}"

    @property
    def total_steps(self) -> int:
        """Steps to t_end at the current time step (exact unless the time step adapts)."""
        return self.solver.steps + int(round((self.t_end - self.solver.time) / self.solver.dt))

    def done(self) -> bool:
        return self.solver.time >= self.t_end - 0.5 * self.solver.dt

    def run(self, requests: list = None) -> str:
        """Run to t_end. Returns the status: 'finished', 'finished: <reason>', 'stopped: <reason>',
        'interrupted' (a signal, named by ``self.signal``) or 'failed: <an output not written>'.

        SIGINT (Ctrl-C) or SIGTERM ends the run after the current step (and its callbacks, where
        some are due), so that no output is left half-written; a second signal interrupts at once.
        ``requests``: the list a caller's ``stop_requests`` fills (it then keeps the signals
        through the run's finish too); without it the run keeps its own.
        """
        requests = [] if requests is None else requests
        start = time.perf_counter()
        resumed = self.solver.steps > 0  # callbacks at the resumed step already ran before the checkpoint
        try:
            with stop_requests(requests):  # a caller's handlers again, if it set them (the same list)
                self.initialize()
                if not resumed:
                    self._run_callbacks()
                while not self.done() and not requests:
                    whole = True
                    for k in range(self.steps_to_next_check()):  # no callback can be due inside this
                        if k and requests:  # stop inside the stretch: at a step where nothing is due
                            whole = False
                            break
                        self.solver.step()
                    faults.reach_step(self.solver.steps)
                    if whole:  # at a step where callbacks may be due: they run, also if a stop was asked
                        self._run_callbacks()
            self.status = "finished" if self.done() or not requests else "interrupted"
            self.clean_stop = True
        except StopSimulation as stop:
            self.status = f"{'finished' if stop.finished else 'stopped'}: {stop.reason}"
            self.stop_details = stop.details
            self.clean_stop = stop.finished
        except Interrupted as stop:
            self.status = "interrupted"
            requests.append(stop.signal)
        except KeyboardInterrupt:  # outside the main thread, Python's own Ctrl-C
            self.status = "interrupted"
            requests.append("SIGINT")
        except OutputError as exc:
            self.fail(exc)
        finally:
            self.signal = requests[0] if requests else None
            self.wall_time += time.perf_counter() - start
        return self.status
