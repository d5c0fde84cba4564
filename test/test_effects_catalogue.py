"""Every registered effect is one complete plugin (diagnose/effects/base.py): its parameters exist
in the model or the sensor chain, its injection sets them away from neutral, its
config/effects/NAME.yaml is what its module renders, the generator can carry it, the controller
either declares what compensates it or logs why it cannot, and a generator case proves it."""
import pytest

from hydraulic_ros.diagnose import effects
from hydraulic_ros.diagnose.channels import SUBSYSTEMS
from hydraulic_ros.diagnose.generator import inject_effects
from hydraulic_ros.model.parameters import PARAMETER_NAMES, SPEC_BY_NAME, default_config_path, load_parameters
from hydraulic_ros.model.sensors import SENSOR_PARAMETERS

NAMES = effects.REGISTERED


def _neutral(name):
    if name in SPEC_BY_NAME:
        return SPEC_BY_NAME[name].default
    return SENSOR_PARAMETERS[name][5]


@pytest.mark.parametrize("name", NAMES)
def test_effect_declares_everything(name):
    e = effects.by_name(name)
    assert e.name == name and e.kind in ("sensor", "valve", "plant")
    assert set(e.subsystems) <= set(SUBSYSTEMS) and e.subsystems
    assert e.signature and e.separating_test and e.meaning
    assert set(e.lookalikes) <= set(NAMES) and name not in e.lookalikes
    assert e.example is not None and e.example_source
    assert bool(e.compensation) != bool(e.not_compensated), "either compensated (how) or not (why)"
    for v in e.variants:
        main = v.params[0]
        assert main.low <= main.neutral <= main.high, main  # "absent" is a value the fit can reach


@pytest.mark.parametrize("name", NAMES)
def test_injection_sets_known_parameters_away_from_neutral(name):
    e = effects.by_name(name)
    base = load_parameters()
    values = e.inject(e.example, base)
    assert values
    for k, v in values.items():
        assert k in PARAMETER_NAMES or k in SENSOR_PARAMETERS, k
    assert any(v != (base[k] if k == "mass" else _neutral(k)) for k, v in values.items()), values
    plant, sensor = inject_effects(base, {name: e.example})  # the generator carries it (validated)
    assert plant != base or sensor


@pytest.mark.parametrize("name", NAMES)
def test_config_file_is_rendered_from_the_module(name):
    e = effects.by_name(name)
    path = default_config_path(f"effects/{name}.yaml")
    with open(path, encoding="utf-8") as fh:
        assert fh.read() == effects.render_config(e), f"{path}: run python -m hydraulic_ros.diagnose.effects --write-config config/effects"


def test_compensation_parameters_are_declared_by_the_controller():
    from hydraulic_ros.nodes.smc_controller import PARAMS

    declared = set(PARAMS.names())
    for name in NAMES:
        e = effects.by_name(name)
        missing = set(e.compensating_parameters) - declared
        assert not missing, (name, missing)
        if e.compensation:
            assert e.compensating_parameters, name


def test_every_effect_is_proven_by_a_generator_case():
    """Every registered effect has a case in the proof catalogue (hydraulic-bench sweep)."""
    from hydraulic_ros.diagnose.proofs import CATALOGUE

    proven = {c.effect for c in CATALOGUE}
    assert set(NAMES) <= proven, set(NAMES) - proven
