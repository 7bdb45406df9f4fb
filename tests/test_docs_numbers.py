"""The figures the docs quote are what the code computes now, to the digits the docs print.

Each figure is read from the docs' text (a table row or a phrase), so an edit of either side
that leaves them apart fails here; a figure matches when the computed value rounds to it.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fabkit.actuators import REGISTRY
from fabkit.actuators.fish_assembly import build as build_fish
from fabkit.analysis.characterize import characterize
from fabkit.control.fish.hydro import tail_added_mass
from fabkit.control.fish.model import tail_chain
from fabkit.control.hw.arm_plants import torque_gain
from fabkit.control.hw.config import RigConfig
from fabkit.control.hw.rig_setup import arm_setup

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NUMBER = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def doc(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def half_unit(printed: str) -> float:
    """Half a unit of the last digit ``printed`` shows: 0.005 for "1.03", 5e-6 for "5.7e-5"."""
    mantissa, _, exponent = printed.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def assert_printed(printed: str, computed: float, what: str) -> None:
    """``computed`` rounds to ``printed`` (with a hair of slack for float formatting)."""
    assert abs(computed - float(printed)) <= half_unit(printed) * (1 + 1e-9), (
        f"{what}: docs print {printed}, the code gives {computed:.6g}"
    )


def row(text: str, label: str) -> list[str]:
    """The cells after ``label`` of the markdown table row ``| label | ... |``."""
    match = re.search(rf"^\|\s*{re.escape(label)}\s*\|(.*)\|\s*$", text, re.MULTILINE)
    assert match, f"no table row {label!r}"
    return [cell.strip() for cell in match.group(1).split("|")]


def number(cell: str) -> str:
    match = re.search(NUMBER, cell)
    assert match, f"no number in {cell!r}"
    return match.group(0)


def phrase(text: str, pattern: str) -> str:
    """The number captured by ``pattern`` (its one group), which must occur in ``text``."""
    match = re.search(pattern, text)
    assert match, f"the docs no longer say {pattern!r}"
    return match.group(1)


def test_actuator_volumes_table():
    text = doc("actuators.md")
    true_row, box_row = row(text, "fabkit true volume"), row(text, "box estimate from parameters")
    for i, name in enumerate(("ribbed", "cylindrical", "pleated")):
        morph = REGISTRY[name]
        actuator = morph.build(morph.params_class())
        assert_printed(number(true_row[i]), actuator.chamber_volume_ml["agonist"], name)
        assert_printed(number(box_row[i]), actuator.table_box_estimate_ml, f"{name} box")


@pytest.mark.parametrize("name", ["ribbed", "cylindrical", "pleated", "fish_tail", "finger"])
def test_readme_chamber_column(name):
    """README's "What you get today": ``N x V ml`` per morphology, N its chambers."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    chambers = row(readme, f"`{name}`")[2]
    match = re.match(rf"(\d+) x ({NUMBER}) ml", chambers)
    assert match, f"README's {name} row: {chambers!r}"
    morph = REGISTRY[name]
    actuator = morph.build(morph.params_class())
    volumes = actuator.chamber_volume_ml
    assert int(match.group(1)) == len(actuator.chambers)
    for side, volume in volumes.items():
        assert_printed(match.group(2), volume, f"README {name} {side}")


def test_hardware_plant_figures():
    text = doc("hardware.md")
    setup = arm_setup(RigConfig())
    assert_printed(
        phrase(text, rf"\(({NUMBER}) for the ribbed default\)"), torque_gain(setup), "zeta"
    )
    k = setup.segment.stiffness_Nm_per_rad
    assert_printed(phrase(text, rf"`EI / L` \(({NUMBER}) N m/rad\)"), k, "k")
    assert_printed(phrase(text, rf"\(tau = ({NUMBER}) s\)"), setup.time_constant_s, "tau")
    length, mass = (number(c) for c in row(text, "length, mass")[0].split(","))
    assert_printed(length, setup.lengths[0] * 1e3, "segment length [mm]")
    assert_printed(mass, setup.segment_mass_kg * 1e3, "segment mass [g]")


@pytest.fixture(scope="module")
def fish():
    return build_fish()


def test_fish_assembly_figures(fish):
    text = doc("fish.md")
    size = re.findall(NUMBER, row(text, "size L x H x W")[1])
    d = fish.dimensions_mm
    for printed, key in zip(size, ("length", "height", "width"), strict=True):
        assert_printed(printed, d[key] / 1e3, f"fish {key} [m]")
    assert_printed(number(row(text, "mass")[1]), fish.mass_kg, "fish mass [kg]")
    gm = number(row(text, "metacentric height")[1])
    assert_printed(gm, fish.metacentric_height_m * 1e3, "metacentric height [mm]")


def test_fish_tail_chain_tables(fish):
    text = doc("fish.md")
    chain = tail_chain(fish)
    water = tail_added_mass(fish, chain)
    columns = {
        "k (N m/rad)": [s.stiffness_Nm_per_rad for s in chain.segments],
        "G (m^3/rad)": [s.gain_m3_per_rad for s in chain.segments],
        "link mass (g)": [s.mass_kg * 1e3 for s in chain.segments],
        "rubber (g)": [s.mass_kg * 1e3 for s in chain.segments],
        "water (g)": [w.mass_kg * 1e3 for w in water],
    }
    for label, values in columns.items():
        cells = row(text, label)
        assert len(cells) == len(values), f"{label}: {len(cells)} columns, {len(values)} links"
        for j, (cell, value) in enumerate(zip(cells, values, strict=True)):
            assert_printed(number(cell), value, f"{label} of link {j}")
    assert_printed(phrase(text, rf"({NUMBER}) kg in all"), sum(w.mass_kg for w in water), "water")
    assert_printed(
        phrase(text, rf"({NUMBER}) m\^3/Pa per chamber"),
        chain.chamber_compliance_m3_per_pa,
        "chamber compliance",
    )
    assert_printed(phrase(text, rf"tau = ({NUMBER}) s"), chain.damping_time_s, "tail tau")


@pytest.mark.parametrize(
    ("printed", "half"), [("1.03", 0.005), ("146", 0.5), ("5.7e-4", 5e-6), ("1e-7", 5e-8)]
)
def test_half_unit_reads_the_printed_precision(printed, half):
    assert half_unit(printed) == pytest.approx(half, rel=1e-12)


def test_characterization_table():
    """docs/reproductions.md, 3.2.2.4: each default segment at the end of its fill."""
    text = doc("reproductions.md")
    for name in ("ribbed", "cylindrical", "pleated"):
        morph = REGISTRY[name]
        result = characterize(morph.build(morph.params_class()))
        pressure, angle, energy, force = (number(c) for c in row(text, name)[1:5])
        assert_printed(pressure, result.pressure_pa[-1] / 1e3, f"{name} pressure [kPa]")
        assert_printed(angle, float(np.degrees(result.angle_rad[-1])), f"{name} angle [deg]")
        assert_printed(energy, result.energy_j[-1], f"{name} fluid energy [J]")
        assert_printed(force, result.blocking_force_n[-1], f"{name} blocking force [N]")
