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
- ``pressure_pair(i, j)``: ``ti.func``, the pressure of the pair (i, j) in the gradient (3) in
  place of P_i + P_j, for water particle i (at most one effect: the local-minimum gradient);
- ``particle_density(i)``: ``ti.func``, particle i's density in the correction, u^{n+1} = u* -
  dt <grad P> / rho_i, in place of rho0 (at most one effect: the sand's two phases);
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
- ``end_of_step()``: ``ti.func``, once at the end of the correction kernel (runs serially);
- ``after_correct()``: host code after the correction kernel, at r^{n+1}; returns True if it moved
  particles (e.g. rigid bodies moved to their new pose).

and for the run around the step: ``export_state()`` / ``import_state(data)`` (checkpoints) and
``figures()`` (summary.json).

An effect that a scene switches on by its parameters declares them in ``parameters`` (``Parameter``:
name, type, default, help, range, and the record's field it sets): every scene then has them, for
``--set name=value``, and ``from_params`` builds the record they ask for. Adding such an effect is one
module in this package (found by ``tmps.effects.registered``) and, to switch it on by default, one
line in a scene's ``Params``.
"""
from dataclasses import asdict, dataclass
import math
import typing

import taichi as ti

from tmps.errors import require


@dataclass(frozen=True)
class Parameter:
    """A scene parameter an effect declares (``--set name=value`` in every scene)."""

    name: str
    type: type  # bool, int, float or str
    default: object
    help: str
    field: typing.Optional[str] = None  # the effect record's field it sets; None: it switches the effect
    low: typing.Optional[float] = None  # the allowed range of a number, each end open or closed
    high: typing.Optional[float] = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple = ()  # the allowed values of a str

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return f"in {'(' if self.open_low or self.low is None else '['}{low}, {high}{')' if self.open_high or self.high is None else ']'}"

    def check(self, value) -> None:
        """InputError naming the parameter unless ``value`` is of its type and in its range."""
        if self.type is bool:
            require(isinstance(value, bool), self.name, value, f"{self.help}: must be true or false")
            return
        if self.type is str:
            require(isinstance(value, str) and (not self.choices or value in self.choices), self.name, value,
                    f"{self.help}: must be " + (self.allowed() if self.choices else "a string"))
            return
        number = (int,) if self.type is int else (int, float)  # an int passes where a float is asked for
        ok = isinstance(value, number) and not isinstance(value, bool) and math.isfinite(value)
        if ok and self.choices:
            ok = value in self.choices
        if ok and self.low is not None:
            ok = value > self.low if self.open_low else value >= self.low
        if ok and self.high is not None:
            ok = value < self.high if self.open_high else value <= self.high
        require(ok, self.name, value, f"{self.help}: must be {self.allowed()}")


@dataclass(frozen=True)
class Effect:
    name: typing.ClassVar[str] = "effect"
    runtime_class: typing.ClassVar[type] = None  # set by ``carried_by``; None where the core step carries it
    parameters: typing.ClassVar[tuple] = ()  # the scene parameters it declares (Parameter)
    sets_pressure_pairs: typing.ClassVar[bool] = False  # its runtime has ``pressure_pair``: (3)'s pairs are then not equal and opposite
    pairs_equal_and_opposite: typing.ClassVar[bool] = False  # ... unless its pairs' pressure is symmetric in i and j
    step_order: typing.ClassVar[int] = 100  # effects switched on by parameters: built, and act at one point of the step, in this order

    def __post_init__(self):
        for parameter in self.parameters:
            if parameter.field is not None:
                parameter.check(getattr(self, parameter.field))

    @classmethod
    def check_params(cls, p) -> None:
        """Check this effect's scene parameters in ``p``, also when they do not switch it on."""
        for parameter in cls.parameters:
            parameter.check(getattr(p, parameter.name))

    @classmethod
    def from_params(cls, p) -> typing.Optional["Effect"]:
        """The record the scene parameters ``p`` ask for, or None: by default the effect is on when its
        switch (the parameter that sets no field) is true, with its fields from the other parameters."""
        switch = next((q for q in cls.parameters if q.field is None), None)
        if switch is None or not getattr(p, switch.name):
            return None
        return cls(**{q.field: getattr(p, q.name) for q in cls.parameters if q.field is not None})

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
    # in_step: its work also runs inside the solver's one-launch step, as the ti.funcs
    # viscous_loops(lists) (before the prediction), pressure_loops(lists, go) (after the pressure),
    # motion_loops(go) -> largest move (after the correction) and slot_loops(go) (after a build in
    # the kernel); its host hooks then run only on the staged path.
    in_step = False
    before_predict = None
    pair_viscosity = None
    pressure_pair = None
    particle_density = None
    predict_particle = None
    after_predict = None
    at_rstar = None
    after_pressure = None
    corrected_particle = None
    end_of_step = None
    after_correct = None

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


class InStepRuntime(EffectRuntime):
    """An ``EffectRuntime`` whose work also runs inside the solver's one-launch step: each of the
    step's in-step hooks does nothing unless the runtime overrides it."""
    in_step = True

    @ti.func
    def viscous_loops(self, lists: ti.template()):
        pass

    @ti.func
    def slot_loops(self, go):
        pass

    @ti.func
    def pressure_loops(self, lists: ti.template(), go):
        pass

    @ti.func
    def motion_loops(self, go):
        return 0.0
