from dataclasses import dataclass

import pytest

from fabkit.errors import ValidationError
from fabkit.params import Params, param


@dataclass(frozen=True)
class Demo(Params):
    prefix = "demo"
    length: float = param(10.0, "mm", lo=1.0, hi=100.0, doc="length")
    count: int = param(3, lo=1, hi=10, kind=int, doc="count")
    pitch: float = param(2.0, "mm", lo=0.1, doc="pitch")
    mode: str = param("a", kind=str, choices=("a", "b"), doc="mode")

    def rules(self):
        if self.count * self.pitch > self.length:
            yield self.fail("count", f"{self.count} x {self.pitch:g} mm exceeds {self.length:g} mm")


def test_defaults_and_round_trip():
    d = Demo()
    assert Demo.from_mapping(d.to_dict()) == d
    assert d.replace(count=4).count == 4


def test_bounds_name_parameter_value_and_rule():
    with pytest.raises(ValidationError) as info:
        Demo(length=0.5)
    assert str(info.value) == "demo.length = 0.5 mm: must be at least 1 mm"
    assert info.value.parameter == "demo.length"


def test_cross_field_rule():
    with pytest.raises(ValidationError, match=r"demo.count = 6: 6 x 2 mm exceeds 10 mm"):
        Demo(count=6)


def test_unknown_key_did_you_mean():
    with pytest.raises(ValidationError, match="did you mean 'length'"):
        Demo.from_mapping({"lenght": 5})


def test_units_in_values():
    assert Demo.from_mapping({"length": "2cm"}).length == pytest.approx(20.0)
    with pytest.raises(ValidationError, match="not a length"):
        Demo.from_mapping({"length": "2kPa"})


def test_integer_and_choice_fields():
    with pytest.raises(ValidationError, match="whole number"):
        Demo(count=2.5)
    assert Demo(count=2.0).count == 2
    with pytest.raises(ValidationError, match="one of 'a', 'b'"):
        Demo(mode="c")
    with pytest.raises(ValidationError, match="number"):
        Demo(length=True)
    with pytest.raises(ValidationError, match="finite"):
        Demo(length=float("inf"), pitch=1.0)


def test_describe_lists_fields():
    rows = Demo.describe()
    assert [r["name"] for r in rows] == ["length", "count", "pitch", "mode"]
    assert rows[0]["unit"] == "mm" and rows[0]["min"] == 1.0


def test_a_material_field_names_a_known_material():
    from fabkit.actuators.ribbed import RibbedParams

    with pytest.raises(ValidationError, match=r"ribbed.body_material = 'ecoflx-00-30': unknown"):
        RibbedParams(body_material="ecoflx-00-30")
    with pytest.raises(ValidationError) as err:
        RibbedParams(body_material="foo")
    assert err.value.parameter == "ribbed.body_material"
    assert RibbedParams(body_material="Dragon Skin 10").body_material == "Dragon Skin 10"


def test_non_finite_and_non_text_values_are_carried_on_the_error():
    """The JSON error showed "value": null for these two rules."""
    from fabkit.actuators.ribbed import RibbedParams

    with pytest.raises(ValidationError) as err:
        RibbedParams(length=float("inf"))
    assert err.value.value == float("inf") and err.value.parameter == "ribbed.length"
    with pytest.raises(ValidationError) as err:
        RibbedParams(body_material=3)
    assert err.value.value == 3


def test_whole_number_takes_python_and_numpy_integers_only():
    import numpy as np

    from fabkit.params import whole_number

    assert whole_number("n", np.int64(5), 1) == 5 and whole_number("n", 2, 2) == 2
    for bad in (True, 2.0, "3", None, 0):
        with pytest.raises(ValidationError, match=r"n = .*: must be a whole number >= 1"):
            whole_number("n", bad, 1)


def test_finite_number_takes_real_finite_numbers_within_its_bounds():
    import numpy as np

    from fabkit.params import finite_number

    assert finite_number("x", np.float32(2.5)) == 2.5 and finite_number("x", 3, above=0) == 3.0
    assert isinstance(finite_number("x", np.int64(4)), float)
    assert finite_number("x", 0.0, at_least=0.0) == 0.0
    for bad in (True, "1", None, np.array([1.0]), float("nan"), float("inf"), 0.0, -1.0):
        with pytest.raises(ValidationError, match=r"x = .*: must be a finite number > 0 \(Pa\)"):
            finite_number("x", bad, above=0.0, unit="Pa")
    with pytest.raises(ValidationError, match=r"x = -0.5: must be a finite number >= 0$") as err:
        finite_number("x", -0.5, at_least=0.0)
    assert err.value.parameter == "x" and err.value.value == -0.5
