"""Each effect declares its own scene parameters (tmps/effects/base.py: Parameter), and every scene
has them: settable with --set, checked before anything runs, and switching on only their effect."""
from dataclasses import fields
import math

import pytest

from tmps.effects import Collision, Effect, Parameter, PressureSmoothing, TimeStepGuard, registered
from tmps.errors import InputError
from tmps.scene import SceneParams, parse_overrides

EFFECTS = registered()
DECLARED = [(effect, q) for effect in EFFECTS for q in effect.parameters]


def test_every_effect_module_is_found_and_every_declared_parameter_is_a_scene_parameter():
    names = {effect.name for effect in EFFECTS}
    assert {"gravity", "viscosity", "free_slip", "collision", "time_step_guard", "surface_test",
            "extrapolated_wall_pressure", "pressure_smoothing", "turbulence", "inflow", "outflow", "periodic"} <= names
    scene_fields = {f.name: f for f in fields(SceneParams)}
    for effect, q in DECLARED:
        assert q.name in scene_fields, (effect.name, q.name)
        assert scene_fields[q.name].default == q.default
    assert len({q.name for _, q in DECLARED}) == len(DECLARED)  # no two effects claim one name


def test_the_default_parameters_switch_on_gravity_and_viscosity_only():
    assert [e.name for e in SceneParams().effects()] == ["gravity", "viscosity"]


@pytest.mark.parametrize("effect,q", DECLARED, ids=lambda x: getattr(x, "name", ""))
def test_each_declared_number_out_of_its_range_is_refused_naming_it(effect, q):
    if q.type is bool:
        with pytest.raises(InputError, match=q.name):
            parse_overrides(SceneParams, [f"{q.name}=maybe"])
        return
    if q.choices:
        bad = ["nonesuch"]
    else:
        bad = [value for value in (q.low, q.high) if value is not None and (q.open_low if value == q.low else q.open_high)]
        bad += [q.low - 1.0] if q.low is not None else []
        bad += [q.high + 1.0] if q.high is not None else []
    assert bad, q
    for value in bad:
        with pytest.raises(InputError, match=q.name):
            SceneParams(**{q.name: value})


def test_the_parameters_set_the_records_fields_and_order_follows_the_step():
    p = SceneParams(collision=True, collision_distance=0.4, restitution=0.5, pressure_smoothing=True, smoothing_alpha=0.5,
                    time_step_guard="stop")
    effects = p.effects()
    assert Collision(distance=0.4, restitution=0.5) in effects
    assert PressureSmoothing(alpha=0.5) in effects and TimeStepGuard(mode="stop") in effects
    orders = [type(e).step_order for e in effects]
    assert orders == sorted(orders)
    assert SceneParams(collision_distance=0.4).effects() == SceneParams().effects()  # a parameter alone switches nothing on


def test_a_parameter_checks_type_and_range():
    q = Parameter("knob", float, 0.5, "a knob", field="knob", low=0, high=1, open_low=True)
    q.check(1.0)
    for bad in (0.0, 1.5, math.nan, "0.5", True):
        with pytest.raises(InputError, match="knob"):
            q.check(bad)
    assert q.allowed() == "in (0, 1]"
    assert issubclass(Collision, Effect) and Collision.from_params(SceneParams()) is None
