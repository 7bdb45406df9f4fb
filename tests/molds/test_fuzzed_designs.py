"""Seeded design fuzzing: perturbed designs of every morphology still give sound solids and a mold
set that passes all its checks, by every process that can make them, and every exported STL
reloads as a closed, consistently oriented mesh.

Each design scales about 40 % of its morphology's float parameters by a factor in
[1 - SPREAD, 1 + SPREAD], one per pair by up to x WIDE either way (the draw is seeded by name,
so a failure names a design that can be rebuilt); draws the parameter validation refuses are
redrawn. Molds are also made with a drawn printer clearance and wall. These runs found seven
geometry defects (docs/architecture.md, Conventions); each also has its own reduced regression
test.
"""

from __future__ import annotations

import io
import math
import os
import random
from functools import partial

import pytest
import trimesh

from fabkit.actuators import REGISTRY, get_morphology
from fabkit.errors import ValidationError
from fabkit.meshio import merge_exact
from fabkit.molds import processes_for
from fabkit.molds.export import make_mold_set, package_files
from fabkit.molds.features import MoldFeatures

#: Relative spread of a perturbed parameter (the +-15 % pass of the fuzz campaign).
SPREAD = 0.15
#: Share of the float parameters a design perturbs.
SHARE = 0.4
#: Designs per (morphology, process) pair; each costs ~2 s at the test's segment count. A stress
#: run raises it: ``FABKIT_FUZZ_DESIGNS=50 python -m pytest -m slow
#: tests/molds/test_fuzzed_designs.py``.
DESIGNS = int(os.environ.get("FABKIT_FUZZ_DESIGNS", "3"))
SEGMENTS = 32
MAX_DRAWS = 100
#: The wide pass: factors up to x1.65 either way (session scans of 270 such designs found one
#: refused mold, since fixed: keys that did not fit a slim pleated design's top half).
WIDE = 1.65
WIDE_DRAWS = 1000

#: Lost wax needs a port on every chamber (the ribbed channels are pierced after casting) and
#: the hand is a printed palm with no chamber (its fingers are finger designs): both are refused
#: (tested in test_lost_wax_designs.py). The ribbed designs are fuzzed by lamination, the palm
#: at the actuator level.
REFUSED = {("ribbed", "lost-wax"), ("hand", "lost-wax")}

PAIRS = [
    (name, proc) for name in REGISTRY for proc in processes_for(name) if (name, proc) not in REFUSED
]


def fuzzed_design(
    name: str,
    index: int,
    segments: int | None = None,
    *,
    wide: bool = False,
    base: dict | None = None,
):
    """The ``index``-th valid perturbed design of morphology ``name``: (params dict, actuator),
    built at ``segments`` (default: the generator's). ``wide``: factors log-uniform in
    [1 / WIDE, WIDE] instead (most such draws break a rule and are redrawn). ``base``: the
    parameters perturbed from, over the defaults (another variant)."""
    morph = get_morphology(name)
    build = morph.build if segments is None else partial(morph.build, segments=segments)
    start = morph.params_class(**(base or {})).to_dict()
    defaults = {k: v for k, v in start.items() if isinstance(v, float)}
    fixed = {k: v for k, v in (base or {}).items() if k not in defaults}
    tag = "".join(f"/{k}={v}" for k, v in sorted((base or {}).items()))
    rng = random.Random(f"fabkit-fuzz/{name}/{index}" + ("/wide" if wide else "") + tag)

    def factor() -> float:
        if wide:
            return math.exp(rng.uniform(-math.log(WIDE), math.log(WIDE)))
        return rng.uniform(1.0 - SPREAD, 1.0 + SPREAD)

    for _ in range(WIDE_DRAWS if wide else MAX_DRAWS):
        kw = {k: v * factor() for k, v in defaults.items() if rng.random() < SHARE}
        try:
            return kw, build(morph.params_class(**fixed, **kw))
        except ValidationError:
            continue
    raise AssertionError(f"{name}: no valid design in {MAX_DRAWS} draws")


def _reloaded_is_sound(data: bytes) -> bool:
    mesh = merge_exact(trimesh.load(io.BytesIO(data), file_type="stl", process=False))
    return mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0


@pytest.mark.slow
@pytest.mark.parametrize("index", range(DESIGNS))
@pytest.mark.parametrize(("name", "process"), PAIRS)
def test_fuzzed_design_molds_pass_every_check(name, process, index):
    kw, act = fuzzed_design(name, index)
    assert act.check() == [], kw
    ms = make_mold_set(act, process, segments=SEGMENTS)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, (kw, failures)
    files, _ = package_files(ms)
    unsound = [
        f for f, data in files.items() if f.endswith(".stl") and not _reloaded_is_sound(data)
    ]
    assert not unsound, (kw, unsound)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "process"), PAIRS)
def test_fuzzed_design_molds_at_another_segment_count(name, process):
    """A design built at 32 segments molded at 64: every mold part is made from the design's
    own solids (outlines, passages, bores), so the checks pass whatever the two counts are."""
    kw, act = fuzzed_design(name, DESIGNS, segments=32)
    assert act.check() == [], kw
    ms = make_mold_set(act, process, segments=64)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, (kw, failures)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "process"), PAIRS)
def test_widely_fuzzed_design_molds_pass_every_check(name, process):
    kw, act = fuzzed_design(name, 0, segments=SEGMENTS, wide=True)
    assert act.check() == [], kw
    ms = make_mold_set(act, process, segments=SEGMENTS)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, (kw, failures)


#: The bidirectional pleated segment (its rods on two levels), thick enough for its channels.
BIDIRECTIONAL = {"variant": "bidirectional", "thickness": 40.0}


@pytest.mark.slow
@pytest.mark.parametrize("index", range(DESIGNS))
def test_fuzzed_bidirectional_pleated_molds_pass_every_check(index):
    kw, act = fuzzed_design("pleated", index, segments=SEGMENTS, base=BIDIRECTIONAL)
    assert act.params.variant == "bidirectional" and act.check() == [], kw
    ms = make_mold_set(act, "lost-wax", segments=SEGMENTS)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, (kw, failures)


#: Printer-dependent mold features drawn over these ranges: the clearance over its whole
#: declared range, the wall from its minimum to 8 mm.
FEATURE_RANGES = {"clearance": (0.05, 2.0), "wall": (0.8, 8.0)}


def fuzzed_features(name: str, process: str, index: int) -> MoldFeatures:
    rng = random.Random(f"fabkit-fuzz-features/{name}/{process}/{index}")
    return MoldFeatures(**{k: rng.uniform(lo, hi) for k, (lo, hi) in FEATURE_RANGES.items()})


@pytest.mark.slow
@pytest.mark.parametrize(("name", "process"), PAIRS)
def test_fuzzed_design_molds_for_another_printer(name, process):
    """A fuzzed design molded with a drawn clearance and wall: a coarse printer's clearance
    must not fail a check (a coverage probe sent a clearance past the cast surface once crossed
    the fish tail's 0.5 mm film at 0.5 mm and refused four of the six designs at 0.8 mm)."""
    kw, act = fuzzed_design(name, DESIGNS + 1, segments=SEGMENTS)
    features = fuzzed_features(name, process, 0)
    ms = make_mold_set(act, process, features, segments=SEGMENTS)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, (kw, features, failures)


@pytest.mark.slow
@pytest.mark.parametrize("clearance", [0.8, 2.0])
@pytest.mark.parametrize(("name", "process"), PAIRS)
def test_default_design_molds_at_a_coarse_clearance(name, process, clearance):
    morph = get_morphology(name)
    act = morph.build(morph.params_class(), segments=SEGMENTS)
    ms = make_mold_set(act, process, MoldFeatures(clearance=clearance), segments=SEGMENTS)
    failures = {c.name: c.message for c in ms.report.checks if not c.passed}
    assert not failures, failures


@pytest.mark.slow
@pytest.mark.parametrize("index", range(2 * DESIGNS))
def test_fuzzed_hand_is_sound(index):
    kw, act = fuzzed_design("hand", index)
    assert act.check() == [], kw
    for item in [*act.parts, *act.chambers]:
        data = item.solid.for_stl().to_trimesh().export(file_type="stl")
        assert _reloaded_is_sound(data), (kw, item.name)


def test_fuzzed_designs_are_reproducible_and_perturbed():
    """The draw is seeded by name: the same index rebuilds the same design, and it differs from
    the default (so the fuzz cannot silently test the default design only)."""
    kw1, _ = fuzzed_design("cylindrical", 0)
    kw2, _ = fuzzed_design("cylindrical", 0)
    assert kw1 == kw2
    defaults = get_morphology("cylindrical").params_class().to_dict()
    assert kw1, "no parameter perturbed"
    assert all(v != defaults[k] for k, v in kw1.items())
    kw_other, _ = fuzzed_design("cylindrical", 1)
    assert kw_other != kw1
