import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fabkit.errors import ValidationError
from fabkit.units import convert, m_to_mm, mm3_to_ml, mm_to_m, parse_quantity


@pytest.mark.parametrize(
    ("text", "unit", "expected"),
    [
        ("60kPa", "pa", 60000.0),
        ("2.8mm", "mm", 2.8),
        ("1.5 cm", "mm", 15.0),
        ("0.31 ml", "mm3", 310.0),
        ("90deg", "rad", 1.5707963267948966),
        ("12", "mm", 12.0),
        ("1e-3 m", "mm", 1.0),
        (" -3.5 mm ", "mm", -3.5),
        ("250kHz", "hz", 250_000.0),
        ("50cm/s", "m/s", 0.5),
        ("10dB", "db", 10.0),
        ("-3 dB", "db", -3.0),
        ("30%", "", 0.3),
    ],
)
def test_parse_quantity(text, unit, expected):
    assert parse_quantity(text, unit) == pytest.approx(expected)


@pytest.mark.parametrize("text", ["abc", "3 furlongs", "12kPa"])
def test_parse_quantity_rejects(text):
    with pytest.raises(
        ValidationError, match="length" if text == "12kPa" else "length_mm|unit|number"
    ):
        parse_quantity(text, "mm", parameter="length_mm")


@pytest.mark.parametrize("text", ["0mm", "-2.8mm", "-1", "0"])
def test_parse_quantity_positive_names_the_parameter_and_the_text(text):
    with pytest.raises(ValidationError, match=rf"--wall = '{text}': must be > 0") as err:
        parse_quantity(text, "m", parameter="--wall", positive=True)
    assert (err.value.parameter, err.value.value) == ("--wall", text)
    assert parse_quantity("2.8mm", "m", parameter="--wall", positive=True) == pytest.approx(2.8e-3)
    with pytest.raises(ValidationError, match="must be > 0"):
        parse_quantity(float("inf"), "m", parameter="--wall", positive=True)


@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_round_trips(x):
    assert m_to_mm(mm_to_m(x)) == pytest.approx(x)
    assert convert(convert(x, "kpa", "psi"), "psi", "kpa") == pytest.approx(x)


def test_volume_conversion():
    assert mm3_to_ml(1000.0) == 1.0


@pytest.mark.parametrize(
    ("text", "unit", "message"),
    [
        ("12kPa", "mm", "unit 'kPa' is not a length (want e.g. mm)"),
        ("3mm", "rad", "unit 'mm' is not an angle (want e.g. rad)"),
        ("3mm", "pa", "unit 'mm' is not a pressure (want e.g. kPa)"),
        ("12mm", "", "takes no unit ('mm' given): it is a plain number"),
    ],
)
def test_a_unit_of_the_wrong_kind_is_named_with_one_that_fits(text, unit, message):
    with pytest.raises(ValidationError) as err:
        parse_quantity(text, unit, parameter="--x")
    assert str(err.value).startswith(f"--x = '{text}': {message}")


def test_rad_per_s_is_an_angular_frequency():
    assert parse_quantity("1rad/s", "rad/s") == 1.0
    assert parse_quantity("1Hz", "rad/s") == pytest.approx(2 * math.pi)
    assert parse_quantity("2 Hz", "rad/s") == pytest.approx(4 * math.pi)


@pytest.mark.parametrize("text", ["1e999mm", "-1e400", "1e309kPa", "1e308m"])
def test_an_overflowing_number_is_refused_as_not_finite(text):
    with pytest.raises(ValidationError, match=r"too large to be finite"):  # typed or converted
        parse_quantity(text, "mm", parameter="--x")


def test_bare_number_messages_spell_the_unit():
    with pytest.raises(ValidationError, match=r"such as '2.8kPa'"):
        parse_quantity("abc", "pa", parameter="--p")
