"""The effect records a scene names and the points of the step where their runtimes act.

An effect is a frozen dataclass of its parameters, deriving from ``Effect``, with a ``name`` for
summaries. Its ``runtime(solver)`` builds the object that does the work, the ``EffectRuntime``
class decorated ``@carried_by(TheEffect)`` (none where the core step carries the effect, as for
gravity and viscosity). The solver builds the runtimes of the named
effects only, right after allocating its own fields and before any kernel runs, so an effect the
scene does not name allocates no field and compiles no code.

A runtime (``EffectRuntime``) allocates its fields in its constructor and contributes at these
points of ``Solver.step`` (each is None unless the runtime defines it):

- ``before_predict()``: host code launching the effect's kernels at r^n, once the neighbour lists
  hold, before the prediction (e.g. an eddy viscosity from the velocity gradient);
- ``pair_viscosity(i, j)``: ``ti.func``, the kinematic viscosity of the pair (i, j) in the
  Laplacian (4) in place of nu (at most one effect: the turbulence model);
- ``predict_particle(i, kind, dt)``: ``ti.func``, inside the prediction kernel, for every live
  particle after the core has moved the fluid to u*, r*; ``kind`` is the particle's kind before the step;
- ``after_predict()``: host code after the prediction kernel (e.g. a new column of inflow), with
  ``after_predict_due()``, which says before the step whether it will act in it (the step runs in
  one launch when no hook acts inside it);
- ``at_rstar()``: host code launching the effect's kernels at r*, after the neighbour lists are
  known to hold and before number density; returns True if it moved particles;
- ``after_pressure()``: host code launching the effect's kernels after number density and
  pressure (10), (9), before the pressure gradient (3) (e.g. a pressure smoothing);
- ``corrected_particle(i, pressure_acceleration)``: ``ti.func``, inside the correction kernel, for
  every fluid particle after u^{n+1}, r^{n+1};
- ``end_of_step()``: ``ti.func``, once at the end of the correction kernel (runs serially).

and for the run around the step: ``export_state()`` / ``import_state(data)`` (checkpoints) and
``figures()`` (summary.json).
"""
from dataclasses import asdict, dataclass
import typing


@dataclass(frozen=True)
class Effect:
    name: typing.ClassVar[str] = "effect"
    runtime_class: typing.ClassVar[type] = None  # set by ``carried_by``; None where the core step carries it

    def runtime(self, solver):
        """The object that carries this effect in ``solver``; None if the core step does."""
        return None if self.runtime_class is None else self.runtime_class(self, solver)

    def grid_options(self) -> dict:
        """Options this effect sets on the neighbour grid (tmps.neighbours.NeighbourGrid)."""
        return {}

    def describe(self) -> dict:
        return {"name": self.name, **asdict(self)}


def carried_by(record_class):
    """Class decorator of an ``EffectRuntime``: ``record_class(...).runtime(solver)`` builds one."""
    def register(runtime_class):
        record_class.runtime_class = runtime_class
        return runtime_class
    return register


class EffectRuntime:
    before_predict = None
    pair_viscosity = None
    predict_particle = None
    after_predict = None
    at_rstar = None
    after_pressure = None
    corrected_particle = None
    end_of_step = None

    def __init__(self, record, solver):
        self.record, self.solver = record, solver
        self.particles = solver.particles

    def after_predict_due(self) -> bool:
        """True if ``after_predict`` will act in the coming step (asked before the step)."""
        return True

    @property
    def name(self) -> str:
        return self.record.name

    def export_state(self) -> dict:
        return {}

    def import_state(self, data: dict) -> None:
        pass

    def figures(self) -> dict:
        return {}
