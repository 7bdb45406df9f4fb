import pytest

from fabkit import spec
from fabkit.errors import SpecError, ValidationError

GOOD = """\
[design]
name = "short-gripper"
morphology = "pleated"

[params]
pleat_count = 8
length = "90mm"
"""


def test_load_and_params(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text(GOOD)
    design = spec.load(path)
    params = design.params()
    assert params.pleat_count == 8 and params.length == pytest.approx(90.0)
    assert design.name == "short-gripper"


def test_round_trip_toml():
    design = spec.loads(GOOD)
    again = spec.loads(design.to_toml())
    assert again.values == design.values and again.morphology == design.morphology


def test_bad_value_reports_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace("pleat_count = 8", "pleat_count = 80"))
    with pytest.raises(SpecError) as info:
        spec.load(path).params()
    assert f"{path}:6:" in str(info.value)
    assert "pleated.pleat_count = 80" in str(info.value)


def test_unknown_param_key_with_line(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text(GOOD.replace("pleat_count", "pleat_cont"))
    with pytest.raises(SpecError, match=r"typo.toml:6: .*did you mean 'pleat_count'"):
        spec.load(path).params()


def test_syntax_error_has_line(tmp_path):
    path = tmp_path / "syntax.toml"
    path.write_text("[design]\nmorphology = \n")
    with pytest.raises(SpecError, match=r"syntax\.toml:2"):
        spec.load(path)


def test_unknown_morphology_and_tables():
    with pytest.raises(SpecError, match="did you mean 'ribbed'"):
        spec.loads('[design]\nmorphology = "ribed"\n')
    with pytest.raises(SpecError, match=r"unknown table \[param\]"):
        spec.loads('[design]\nmorphology = "ribbed"\n[param]\nx = 1\n')


def test_overrides():
    design = spec.loads(GOOD).with_overrides(["pleat_count=9", "width=40mm"])
    assert design.params().pleat_count == 9
    assert design.params().width == pytest.approx(40.0)
    with pytest.raises(ValidationError, match="key=value"):
        spec.design_for("ribbed").with_overrides(["oops"])


def test_default_design_is_pleated_gripper():
    d = spec.default_design()
    assert d.morphology == "pleated" and d.params().variant == "unidirectional"


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("process = 3", r"\[design\] process = 3: must be text"),
        ('process = ["lamination"]', r"process = \['lamination'\]: must be text"),
        ("name = true", r"name = True: must be text"),
    ],
)
def test_design_keys_must_be_text_and_name_their_line(line, message):
    with pytest.raises(SpecError, match=message) as err:
        spec.loads(f'[design]\nmorphology = "ribbed"\n{line}\n', source="s.toml")
    assert "s.toml:3:" in str(err.value)


def test_a_morphology_that_is_not_text_lists_every_morphology():
    from fabkit.actuators import REGISTRY

    with pytest.raises(SpecError) as err:
        spec.loads("[design]\nmorphology = 3\n", source="s.toml")
    assert "not 3" in str(err.value) and all(f'"{n}"' in str(err.value) for n in REGISTRY)


def test_an_empty_spec_path_is_named():
    with pytest.raises(SpecError, match="the spec path is empty"):
        spec.load("")


MOLD_TABLE = """
[mold]
wall = "4mm"
clearance = 0.3
"""
WITH_MOLD = GOOD + MOLD_TABLE


def test_a_mold_table_gives_the_mold_features_and_round_trips(tmp_path):
    design = spec.loads(WITH_MOLD)
    f = design.features()
    assert f.wall == pytest.approx(4.0) and f.clearance == pytest.approx(0.3)
    again = spec.loads(design.to_toml())
    assert again.mold == design.mold and again.features() == f
    # without one the defaults, and --set mold.KEY=VALUE lands in it where molds are made
    plain = spec.loads(GOOD)
    assert plain.features() == type(f)()
    moved = plain.with_overrides(["mold.wall=5mm", "pleat_count=9"], mold=True)
    assert moved.features().wall == pytest.approx(5.0) and moved.values["pleat_count"] == 9
    assert "[mold]" in moved.to_toml() and 'wall = "5mm"' in moved.to_toml()
    # elsewhere a mold.* key is just an unknown parameter
    with pytest.raises(ValidationError, match=r"mold\.wall"):
        plain.with_overrides(["mold.wall=5mm"]).params()


def test_a_bad_mold_feature_names_the_file_and_line(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text(WITH_MOLD.replace('wall = "4mm"', "wal = 4"))
    with pytest.raises(SpecError, match=r"wal") as err:
        spec.load(path).features()
    assert err.value.line == WITH_MOLD.splitlines().index('wall = "4mm"') + 1
    with pytest.raises(SpecError, match=r"\[mold\] must be a table"):
        spec.loads("mold = 3\n" + GOOD)
