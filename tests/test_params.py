import math

import pytest

from wmr_gym.params import THESIS_PARAMS, RobotParams


def test_table1_values_and_derived():
    p = THESIS_PARAMS
    assert p.wheel_radius_m == 0.18 and p.gear_ratio == 4.0 and p.motor_torque_max_nm == 30.0
    assert p.total_mass_kg == pytest.approx(120.5 + 2 * 1.55)
    loaded = p.replace(load_mass_kg=20.0)
    assert loaded.total_mass_kg == pytest.approx(p.total_mass_kg + 20.0)
    assert loaded.yaw_inertia_kg_m2 > p.yaw_inertia_kg_m2
    assert loaded.com_height_m > p.com_height_m  # the load sits on top of the body
    assert sum(p.rest_normal_loads_n) == pytest.approx(p.total_mass_kg * 9.81)


@pytest.mark.parametrize(
    "field,value",
    [
        ("body_mass_kg", 0.0),
        ("wheel_radius_m", -0.1),
        ("half_track_m", math.nan),
        ("load_mass_kg", -1.0),
        ("gear_ratio", math.inf),
    ],
)
def test_invalid_values_name_field_and_value(field, value):
    with pytest.raises(ValueError) as e:
        RobotParams(**{field: value})
    assert field in str(e.value) and repr(value) in str(e.value)


def test_torque_limits_ordered():
    with pytest.raises(ValueError, match="motor_torque_min_nm"):
        RobotParams(motor_torque_min_nm=30.0, motor_torque_max_nm=30.0)


def test_frozen():
    with pytest.raises(AttributeError):
        THESIS_PARAMS.body_mass_kg = 1.0  # type: ignore[misc]
