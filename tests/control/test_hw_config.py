"""hw.toml loading and validation."""

from __future__ import annotations

from pathlib import Path

import pytest

from fabkit.control.hw.config import EMULATED, RigConfig, load_config, loads_config
from fabkit.control.hw.rig_setup import arm_setup, default_limits, resolve_channels
from fabkit.errors import ValidationError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hw.toml"


def channels(n=1, **extra) -> str:
    out = []
    for s in range(n):
        for k, side in enumerate(("agonist", "antagonist")):
            fields = {"name": f"c{s}{k}", "device": 11 + 2 * s + k, "segment": s, "side": side}
            fields.update(extra if (s, k) == (0, 0) else {})
            body = "\n".join(
                f"{key} = {value!r}".replace("'", '"') for key, value in fields.items()
            )
            out.append(f"[[channels]]\n{body}\n")
    return "\n".join(out)


def rig(body: str = "", n: int = 1) -> str:
    return f'[arm]\nsegments = {n}\n[ports.jrk]\npath = "emulated"\n{body}'


def test_the_example_rig_loads():
    cfg = load_config(EXAMPLE)
    assert cfg.name == "six-segment arm" and cfg.rate_hz == 50.0
    assert [p.name for p in cfg.ports] == ["left", "right"] and cfg.emulated
    assert len(cfg.channels) == 12
    assert {c.device for c in cfg.channels} == set(range(11, 23))
    assert {(c.segment, c.side) for c in cfg.channels} == {
        (s, side) for s in range(6) for side in ("agonist", "antagonist")
    }
    assert cfg.mocap.multicast == "239.255.42.99" and cfg.mocap.natnet_version == (3, 0)
    assert len(cfg.mocap.marker_sets) == 7
    assert cfg.plant == "quasistatic"
    assert all(c.lo is None and c.hi is None for c in cfg.channels)  # limits = "auto"


def test_the_example_rig_derives_its_limits_like_the_built_in_rig():
    cfg = load_config(EXAMPLE)
    setup = arm_setup(cfg)
    lo, hi = default_limits(RigConfig(), arm_setup(RigConfig()))
    resolved = resolve_channels(cfg, setup)
    assert all((c.lo, c.hi) == (lo, hi) for c in resolved)
    assert all(c.lo < c.safe < c.hi for c in resolved)
    # the derived limits sit strictly inside the stroke, symmetric about the pre-load
    assert 0 < lo < 500 < hi < 1000 and lo + hi == pytest.approx(1000, abs=0.2)


@pytest.mark.parametrize(
    ("fields", "expected"),
    [
        ({"limits": "auto"}, (None, None)),
        ({}, (None, None)),  # omitted: auto
        ({"limits": [380, 620]}, (380.0, 620.0)),
        ({"lo": 300.0, "hi": 700.0}, (300.0, 700.0)),
        ({"lo": "auto", "hi": 700.0}, (None, 700.0)),
    ],
)
def test_limits_auto_or_explicit(fields, expected):
    cfg = loads_config(rig(channels(**fields)))
    ch = cfg.channels[0]
    assert (ch.lo, ch.hi) == expected
    resolved = resolve_channels(cfg, arm_setup(cfg))[0]
    auto = default_limits(cfg, arm_setup(cfg))
    assert resolved.lo == (auto[0] if expected[0] is None else expected[0])
    assert resolved.hi == (auto[1] if expected[1] is None else expected[1])


def test_a_derived_limit_that_empties_the_channel_is_an_error():
    cfg = loads_config(rig(channels(lo=650.0)))  # hi auto (~620) falls below lo
    with pytest.raises(ValidationError, match=r"channels\[0\]\.hi = [\d.]+: .*lo = 650.*'auto'"):
        resolve_channels(cfg, arm_setup(cfg))
    cfg = loads_config(rig(channels(safe=900.0)))
    with pytest.raises(ValidationError, match=r"channels\[0\]\.safe = 900: must lie in lo\.\.hi"):
        resolve_channels(cfg, arm_setup(cfg))


def test_defaults_make_a_built_in_emulated_rig():
    cfg = loads_config("")
    assert cfg == RigConfig(name="rig", source="<string>")
    assert cfg.ports[0].path == EMULATED and cfg.emulated and cfg.channels == ()


def test_a_full_channel_map_loads():
    cfg = loads_config(rig(channels(2), n=2))
    assert [c.name for c in cfg.channels] == ["c00", "c01", "c10", "c11"]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[rig]\nrate_hz = -5\n", r"rig\.rate_hz = -5: must be > 0"),
        ("[rig]\nrat_hz = 50\n", r"rig\.rat_hz.*unknown key.*did you mean 'rate_hz'"),
        ("[safety]\nstall_action = 'deflat'\n", r"stall_action.*hold, deflate.*'deflate'"),
        ("[mocap]\nnatnet_version = '4.1'\n", r"natnet_version = '4\.1'.*only NatNet 3\.x"),
        ("[ports.jrk]\nbaudrate = 9600\n", r"ports\.jrk\.path.*required"),
        ("[control]\nstatic_gain_rad_per_m = [1.0, 2.0]\n", r"one per segment"),
        ("[mocap]\nmarker_sets = ['a']\n", r"needs 7 names"),
        ("[link]\nenabled = 'yes'\n", r"link\.enabled = 'yes': must be true or false"),
        ("[rig]\nplant = 'mujoko'\n", r"rig\.plant = 'mujoko'.*quasistatic, mujoco.*'mujoco'"),
        ("nonsense = [", r"not valid TOML"),
        ("[surprise]\n", r"hw\.surprise.*unknown key"),
    ],
)
def test_bad_values_name_the_key_the_value_and_the_rule(text, match):
    with pytest.raises(ValidationError, match=match):
        loads_config(text)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (channels(side="agonistt"), r"side = 'agonistt'.*did you mean 'agonist'"),
        (channels(device=200), r"device = 200: must be <= 127"),
        (channels(port="jkr"), r"port = 'jkr'.*did you mean 'jrk'"),
        (channels(target_at_max=0), r"target_at_max = 0: must differ"),
        (channels(lo=700, hi=600), r"hi = 600.0: must be above lo"),
        (channels(safe=50.0, lo=100.0), r"safe = 50.0: must lie in lo\.\.hi"),
        (channels(device=12), r"duplicate port and device"),
        (channels(segment=3), r"segment = 3: must be <= 0"),
        (channels(colour="red"), r"colour.*unknown key"),
        (channels(limits="automatic"), r"limits = 'automatic': must be \"auto\" or \[lo, hi\]"),
        (channels(limits=[1, 2, 3]), r"limits = \[1, 2, 3\]: must be"),
        (channels(limits=[0, 1200]), r"limits = \[0, 1200\]: must be"),
        (channels(limits="auto", lo=1.0), r"limits = 'auto': give either limits or lo/hi"),
        (channels(lo="low"), r"lo = 'low': must be a number of ticks or \"auto\""),
        (channels().split("[[channels]]")[1].join(["[[channels]]", ""]), r"is not mapped"),
    ],
)
def test_channel_map_errors(body, match):
    with pytest.raises(ValidationError, match=match):
        loads_config(rig(body))


def test_compact_protocol_allows_one_device_per_line():
    text = rig(channels()).replace('path = "emulated"', 'path = "emulated"\nprotocol = "compact"')
    with pytest.raises(ValidationError, match="one device per line"):
        loads_config(text)


def test_unreadable_files_are_validation_errors(tmp_path):
    with pytest.raises(ValidationError, match="cannot read rig config"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "hw.toml"
    bad.write_text("[rig]\nrate_hz = 'fast'\n")
    with pytest.raises(ValidationError, match=r"hw\.toml: rig\.rate_hz = 'fast'"):
        load_config(bad)
