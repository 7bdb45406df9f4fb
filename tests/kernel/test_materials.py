"""Tests for the materials database (fabkit.materials) and `fabkit materials`."""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import fields
from importlib import resources

import pytest
from click.testing import CliRunner

from fabkit.errors import ValidationError
from fabkit.materials import (
    FIT_MODELS,
    Material,
    all_materials,
    get_material,
    mix_masses,
    parse_materials,
)

REQUIRED_KEYS = {
    "ecoflex-00-30",
    "ecoflex-00-50",
    "dragon-skin-10",
    "dragon-skin-30",
    "mold-star-15",
    "mold-star-30",
    "sorta-clear-40",
    "beeswax",
    "acetal",
    "pla",
    "silicone-tubing",
    "glass-bubbles",
    "carbon-fiber-rod",
}
NUMERIC_FIELDS = [
    f.name
    for f in fields(Material)
    if f.name.endswith(("_pa", "_min", "_c", "_kg_m3")) or f.name in ("elongation_at_break",)
] + ["mix_ratio_by_mass"]

MINIMAL = """
[references]
TB = "a data sheet"

[materials.test-rubber]
name = "Test Rubber"
kind = "elastomer"
density_kg_m3 = 1100.0
mix_ratio_by_mass = [1.0, 1.0]

[[materials.test-rubber.hyperelastic]]
model = "neo-hookean"
coefficients = { mu = 1.0e5 }
source = "[TB]"

[materials.test-rubber.sources]
"density_kg_m3, mix_ratio_by_mass" = "[TB], p. 1"
"""


def parse_materials_round_trip(material: Material) -> Material:
    from fabkit.materials import _material_from_mapping

    return _material_from_mapping(material.key, material.to_dict())


def by_key() -> dict[str, Material]:
    return {m.key: m for m in all_materials()}


def test_required_materials_present_and_sorted() -> None:
    keys = [m.key for m in all_materials()]
    assert set(keys) >= REQUIRED_KEYS
    assert keys == sorted(keys)
    assert all_materials() is all_materials()  # cached


@pytest.mark.parametrize("material", all_materials(), ids=lambda m: m.key)
def test_every_numeric_field_has_a_source(material: Material) -> None:
    for name in NUMERIC_FIELDS:
        if getattr(material, name) is not None:
            assert material.sources.get(name, "").strip(), f"{material.key}.{name} has no source"
    citations = [*material.sources.values(), *(fit.source for fit in material.hyperelastic)]
    for citation in citations:
        assert citation.strip()
        assert not re.search(r"\[[A-Z][A-Z0-9-]*\]", citation), "unexpanded reference tag"


def test_density_plausible() -> None:
    mats = by_key()
    for m in mats.values():
        assert m.density_kg_m3 > 0
        if m.kind == "elastomer":
            assert 1000 <= m.density_kg_m3 <= 1300, m.key
    assert 950 <= mats["beeswax"].density_kg_m3 <= 970
    assert 100 <= mats["glass-bubbles"].density_kg_m3 <= 200
    assert mats["acetal"].density_kg_m3 > mats["pla"].density_kg_m3 > 1000


def test_every_elastomer_has_neo_hookean_fit() -> None:
    for m in all_materials():
        if m.kind == "elastomer":
            assert m.fit("neo-hookean").coefficients["mu"] > 0
        for fit in m.hyperelastic:
            assert fit.model in FIT_MODELS


@pytest.mark.parametrize(
    "material",
    [m for m in all_materials() if m.hyperelastic and m.youngs_modulus_pa is not None],
    ids=lambda m: m.key,
)
def test_fits_agree_with_youngs_modulus(material: Material) -> None:
    # E = 3 mu for Neo-Hookean; E = 6 C10 for Yeoh. The Neo-Hookean and Yeoh fits were made over
    # different strain ranges (<= 50 % and <= 300 %), so their agreement is a real check.
    assert material.youngs_modulus_pa is not None
    for fit in material.hyperelastic:
        ratio = fit.youngs_modulus_pa / material.youngs_modulus_pa
        assert 0.75 <= ratio <= 1.25, (material.key, fit.model, ratio)


def test_yeoh_stress_positive_and_rising_over_fit_range() -> None:
    for m in all_materials():
        for fit in m.hyperelastic:
            if fit.model != "yeoh":
                continue
            c = fit.coefficients
            assert fit.max_strain is not None
            last = 0.0
            for i in range(1, 61):
                lam = 1.0 + fit.max_strain * i / 60
                i1 = lam**2 + 2.0 / lam - 3.0
                dw = c["C10"] + 2 * c.get("C20", 0.0) * i1 + 3 * c.get("C30", 0.0) * i1**2
                stress = 2.0 * (lam - lam**-2) * dw
                assert stress > last, (m.key, lam)
                last = stress


def test_stiffness_follows_shore_within_measured_series() -> None:
    mats = by_key()
    series = [
        "ecoflex-00-30",
        "ecoflex-00-50",
        "dragon-skin-10",
        "dragon-skin-30",
        "sorta-clear-40",
    ]
    moduli = [mats[k].youngs_modulus_pa for k in series]
    assert moduli == sorted(moduli), moduli
    yeoh = [mats[k].fit("yeoh").coefficients["C10"] for k in series]
    assert yeoh == sorted(yeoh)
    estimated = ["mold-star-15", "mold-star-30", "silicone-tubing"]
    est = [mats[k].youngs_modulus_pa for k in estimated]
    assert est == sorted(est)


def test_gent_estimates_reproduce_published_100_percent_modulus() -> None:
    # Mold Star fits are Gent estimates; their Neo-Hookean stress at 100 % strain,
    # mu*(2 - 1/4), should land near the TB's 100 % modulus (independent data).
    for key in ("mold-star-15", "mold-star-30"):
        m = get_material(key)
        predicted = m.fit("neo-hookean").coefficients["mu"] * 1.75
        assert m.modulus_100_pa is not None
        assert predicted == pytest.approx(m.modulus_100_pa, rel=0.25), key


def test_thesis_tail_density_from_glass_bubbles() -> None:
    # Thesis: silicone (Dragon Skin 10) and microbubbles mixed 40:1 by mass give 0.94 g/cm^3.
    rubber, bubbles = get_material("dragon-skin-10"), get_material("glass-bubbles")
    specific_volume = (40 / 41) / rubber.density_kg_m3 + (1 / 41) / bubbles.density_kg_m3
    assert 1.0 / specific_volume == pytest.approx(940.0, rel=0.03)


def test_beeswax_temperatures_from_thesis() -> None:
    wax = get_material("beeswax")
    assert wax.melt_temperature_c == pytest.approx(63.0)
    assert wax.pour_temperature_c == pytest.approx(95.0)
    assert wax.mix_ratio_by_mass is None and wax.hyperelastic == ()


def test_mix_ratios() -> None:
    assert get_material("sorta-clear-40").mix_ratio_by_mass == (10.0, 1.0)
    assert get_material("ecoflex-00-30").mix_ratio_by_mass == (1.0, 1.0)
    # the Mold Star data sheets give 1A:1B by volume only; Ecoflex's by weight (or volume)
    assert get_material("mold-star-30").mix_ratio_basis == "volume"
    assert get_material("mold-star-15").mix_ratio_basis == "volume"
    assert get_material("ecoflex-00-30").mix_ratio_basis is None
    again = parse_materials_round_trip(get_material("mold-star-30"))
    assert again.mix_ratio_basis == "volume"


@pytest.mark.parametrize("total", [0.001, 0.25, 3.7])
def test_mix_masses_sum_and_ratio(total: float) -> None:
    for key in ("sorta-clear-40", "ecoflex-00-30", "mold-star-30"):
        m = get_material(key)
        a, b = mix_masses(m, total)
        assert a + b == pytest.approx(total, rel=1e-12)
        ra, rb = m.mix_ratio_by_mass or (math.nan, math.nan)
        assert a / b == pytest.approx(ra / rb, rel=1e-12)
    a, b = mix_masses(get_material("sorta-clear-40"), 0.11)
    assert (a, b) == pytest.approx((0.1, 0.01))


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_mix_masses_rejects_bad_mass(bad: float) -> None:
    with pytest.raises(ValidationError) as info:
        mix_masses(get_material("ecoflex-00-30"), bad)
    assert info.value.parameter == "total_mass_kg"


def test_mix_masses_rejects_single_part_material() -> None:
    with pytest.raises(ValidationError, match="beeswax"):
        mix_masses(get_material("beeswax"), 1.0)


@pytest.mark.parametrize(
    "name", ["ecoflex-00-30", "Ecoflex 00-30", "ecoflex_00_30", "  ECOFLEX 00 30 ", "Ecoflex_00-30"]
)
def test_get_material_tolerant_names(name: str) -> None:
    assert get_material(name).key == "ecoflex-00-30"


def test_get_material_by_display_name() -> None:
    assert get_material("Dragon Skin 10 MEDIUM").key == "dragon-skin-10"
    assert get_material("Mold Star 15 SLOW").key == "mold-star-15"


def test_unknown_material_suggests() -> None:
    with pytest.raises(ValidationError) as info:
        get_material("ecoflex-00-35")
    err = info.value
    assert err.parameter == "material"
    assert err.value == "ecoflex-00-35"
    assert "did you mean 'ecoflex-00-30'" in str(err) or "did you mean 'ecoflex-00-50'" in str(err)
    assert "sorta-clear-40" in str(err)  # lists the keys


def test_fit_unknown_model_lists_available() -> None:
    with pytest.raises(ValidationError) as info:
        get_material("mold-star-15").fit("ogden")
    message = str(info.value)
    assert "mold-star-15" in message and "ogden" in message and "neo-hookean" in message
    assert get_material("ecoflex-00-30").fit("Neo_Hookean").model == "neo-hookean"


def test_to_dict_round_trips_and_is_json() -> None:
    text = json.dumps([m.to_dict() for m in all_materials()])
    doc = {"materials": {d.pop("key"): d for d in json.loads(text)}}
    again = parse_materials(_to_toml(doc))
    assert again == all_materials()


def test_bundled_file_is_plain_toml_with_expected_shape() -> None:
    path = resources.files("fabkit") / "data" / "materials.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["format"] == 1
    assert set(doc["materials"]) == {m.key for m in all_materials()}


def test_parse_minimal_document() -> None:
    (m,) = parse_materials(MINIMAL)
    assert m.sources["density_kg_m3"] == "a data sheet, p. 1"
    assert m.fit("neo-hookean").source == "a data sheet"


@pytest.mark.parametrize(
    ("edit", "culprit"),
    [
        (lambda t: t.replace("density_kg_m3 = 1100.0", "density_kg_m3 = -5.0"), "density_kg_m3"),
        (
            lambda t: t.replace('"density_kg_m3, mix_ratio_by_mass"', "mix_ratio_by_mass"),
            "density_kg_m3",
        ),
        (lambda t: t.replace('kind = "elastomer"', 'kind = "elastomer"\ncolour = "red"'), "colour"),
        (lambda t: t.replace('kind = "elastomer"', 'kind = "rubber"'), "kind"),
        (lambda t: t.replace("mu = 1.0e5", "C10 = 1.0e5"), "coefficients"),
        (lambda t: t.replace('source = "[TB]"', 'source = "[NOPE]"'), "source"),
        (lambda t: t.replace('source = "[TB]"', 'source = ""'), "source"),
        (lambda t: t.replace('kind = "elastomer"', 'kind = "elastomer"\nshore = "hard"'), "shore"),
        (lambda t: t.replace("[1.0, 1.0]", "[1.0, 0.0]"), "mix_ratio_by_mass"),
        (
            lambda t: t.replace("[1.0, 1.0]", '[1.0, 1.0]\nmix_ratio_basis = "weight"'),
            "mix_ratio_basis",
        ),
        (  # a basis with no ratio to qualify
            lambda t: t.replace(
                "mix_ratio_by_mass = [1.0, 1.0]", 'mix_ratio_basis = "volume"'
            ).replace('"density_kg_m3, mix_ratio_by_mass"', "density_kg_m3"),
            "mix_ratio_basis",
        ),
    ],
)
def test_validation_names_material_and_field(edit, culprit: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValidationError) as info:
        parse_materials(edit(MINIMAL))
    message = str(info.value)
    assert "test-rubber" in message and culprit in message, message


def test_elastomer_without_neo_hookean_is_rejected() -> None:
    text = MINIMAL.replace('model = "neo-hookean"', 'model = "yeoh"').replace("mu =", "C10 =")
    with pytest.raises(ValidationError, match="neo-hookean"):
        parse_materials(text)


# --- CLI -------------------------------------------------------------------------------------


def _run(*args: str):  # type: ignore[no-untyped-def]
    from fabkit.cli.main import cli

    return CliRunner().invoke(cli, ["materials", *args])


def test_cli_list_json() -> None:
    result = _run("list", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert {d["key"] for d in data} == {m.key for m in all_materials()}


def test_cli_list_table() -> None:
    result = _run("list")
    assert result.exit_code == 0, result.output
    assert "ecoflex-00-30" in result.output and "neo-hookean, yeoh" in result.output
    assert "1.07" in result.output  # density in g/cm3


def test_cli_show_text_and_json() -> None:
    result = _run("show", "Sorta-Clear 40")
    assert result.exit_code == 0, result.output
    assert "10:1" in result.output and "sources:" in result.output
    result = _run("show", "beeswax", "--json")
    assert json.loads(result.output)["pour_temperature_c"] == 95.0


def test_cli_show_unknown_exits_2_with_one_error_line() -> None:
    result = _run("show", "nope")
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and "nope" in lines[0]


def _to_toml(doc: dict) -> str:  # type: ignore[type-arg]
    """Tiny TOML writer for the round-trip test (strings, numbers, lists, nested tables)."""

    def value(v: object) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + " }"
        return repr(float(v))  # type: ignore[arg-type]

    out = []
    for key, mat in doc["materials"].items():
        out.append(f"[materials.{key}]")
        for k, v in mat.items():
            if k not in ("hyperelastic", "sources"):
                out.append(f"{k} = {value(v)}")
        for fit in mat["hyperelastic"]:
            out.append(f"[[materials.{key}.hyperelastic]]")
            out.extend(f"{k} = {value(v)}" for k, v in fit.items())
        out.append(f"[materials.{key}.sources]")
        out.extend(f"{json.dumps(k)} = {value(v)}" for k, v in mat["sources"].items())
    return "\n".join(out) + "\n"


def test_a_misspelt_fit_model_gets_a_suggestion():
    from fabkit.materials import get_material

    with pytest.raises(ValidationError, match=r"'yoeh' hyperelastic fit \(did you mean 'yeoh'\?\)"):
        get_material("ecoflex-00-30").fit("yoeh")
