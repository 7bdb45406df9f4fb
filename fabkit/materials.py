"""The materials database: typed, validated, sourced material data.

The data live in ``fabkit/data/materials.toml`` (SI units: kg/m^3, Pa, minutes, degC; elongation
as a fraction). Every numeric value carries a citation in the material's ``sources`` table; the
loader refuses a file where one is missing, so nothing unsourced reaches a build sheet or a model.

>>> m = get_material("Ecoflex 00-30")
>>> m.fit("neo-hookean").coefficients["mu"]  # Pa
15200.0
>>> mix_masses(m, 0.100)  # kg of part A, part B
(0.05, 0.05)
"""

from __future__ import annotations

import functools
import logging
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from types import MappingProxyType
from typing import Any

from fabkit.errors import ValidationError
from fabkit.suggest import did_you_mean

__all__ = [
    "FIT_MODELS",
    "KINDS",
    "MIX_RATIO_BASES",
    "HyperelasticFit",
    "Material",
    "all_materials",
    "get_material",
    "mix_masses",
    "parse_materials",
]

logger = logging.getLogger(__name__)

KINDS: tuple[str, ...] = ("elastomer", "wax", "plastic", "filler", "composite", "metal")
FIT_MODELS: tuple[str, ...] = ("neo-hookean", "mooney-rivlin", "yeoh", "ogden")
#: What a data sheet's two-part ratio is given by, when not by mass (``mix_ratio_basis``).
MIX_RATIO_BASES: tuple[str, ...] = ("volume",)

# field name -> True when the value is numeric (and therefore needs a source)
_FIELDS: dict[str, bool] = {
    "name": False,
    "kind": False,
    "density_kg_m3": True,
    "shore": False,
    "mix_ratio_by_mass": True,
    "mix_ratio_basis": False,
    "pot_life_min": True,
    "cure_time_min": True,
    "tensile_strength_pa": True,
    "elongation_at_break": True,
    "modulus_100_pa": True,
    "youngs_modulus_pa": True,
    "melt_temperature_c": True,
    "pour_temperature_c": True,
    "notes": False,
    "hyperelastic": False,
    "sources": False,
}
# numeric fields that must be > 0 when given (temperatures may be any finite value)
_POSITIVE = (
    "density_kg_m3",
    "pot_life_min",
    "cure_time_min",
    "tensile_strength_pa",
    "elongation_at_break",
    "modulus_100_pa",
    "youngs_modulus_pa",
)
# Shore hardness: "00-30" (Shore 00), "15A", "80D"
_SHORE_RE = re.compile(r"^(00-\d{1,3}|\d{1,3}[AD])$")
_KEY_RE = re.compile(r"^[a-z0-9]+(-[a-z0-9]+)*$")
_FIT_KEYS = frozenset({"model", "coefficients", "source", "max_strain"})
_FIT_COEFFS: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    # model -> (required, allowed)
    "neo-hookean": (frozenset({"mu"}), frozenset({"mu"})),
    "mooney-rivlin": (frozenset({"C10", "C01"}), frozenset({"C10", "C01"})),
    "yeoh": (frozenset({"C10"}), frozenset({"C10", "C20", "C30"})),
}
_OGDEN_RE = re.compile(r"^(mu|alpha)([1-9])$")
_TAG_RE = re.compile(r"\[([A-Z][A-Z0-9-]*)\]")


def _normalize(name: str) -> str:
    """``"Ecoflex 00_30"`` -> ``"ecoflex-00-30"``: lower case, runs of other characters -> '-'."""
    return re.sub(r"[^a-z0-9]+", "-", name.strip().lower()).strip("-")


@dataclass(frozen=True)
class HyperelasticFit:
    """One published or derived hyperelastic fit (incompressible).

    ``coefficients`` are in Pa except Ogden's dimensionless ``alpha_i``. Conventions:
    neo-Hookean ``W = mu/2 (I1-3)``; Mooney-Rivlin ``W = C10 (I1-3) + C01 (I2-3)``; Yeoh
    ``W = sum Ci0 (I1-3)^i``; Ogden ``W = sum mu_i/alpha_i (l1^a_i + l2^a_i + l3^a_i - 3)``.
    ``max_strain`` is the largest engineering strain of the data the fit was made on, if known.
    """

    model: str
    coefficients: Mapping[str, float]
    source: str
    max_strain: float | None = None

    @property
    def shear_modulus_pa(self) -> float:
        """Initial (small-strain) shear modulus implied by the fit, in Pa."""
        c = self.coefficients
        if self.model == "neo-hookean":
            return c["mu"]
        if self.model == "mooney-rivlin":
            return 2.0 * (c["C10"] + c["C01"])
        if self.model == "yeoh":
            return 2.0 * c["C10"]
        n = len(c) // 2
        return sum(c[f"mu{i}"] * c[f"alpha{i}"] for i in range(1, n + 1)) / 2.0

    @property
    def youngs_modulus_pa(self) -> float:
        """Initial Young's modulus implied by the fit, ``E = 3 mu`` (incompressible), in Pa."""
        return 3.0 * self.shear_modulus_pa

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "model": self.model,
            "coefficients": dict(self.coefficients),
            "source": self.source,
        }
        if self.max_strain is not None:
            out["max_strain"] = self.max_strain
        return out


@dataclass(frozen=True)
class Material:
    """A casting or structural material with its properties and their sources (SI units)."""

    key: str
    name: str
    kind: str
    density_kg_m3: float
    shore: str | None = None
    mix_ratio_by_mass: tuple[float, float] | None = None
    #: None: the data sheet's ratio is by mass (or either); "volume": it gives a volume ratio
    #: only, which ``mix_ratio_by_mass`` takes by mass on the assumption of equal part densities
    mix_ratio_basis: str | None = None
    pot_life_min: float | None = None
    cure_time_min: float | None = None
    tensile_strength_pa: float | None = None
    elongation_at_break: float | None = None
    modulus_100_pa: float | None = None
    youngs_modulus_pa: float | None = None
    melt_temperature_c: float | None = None
    pour_temperature_c: float | None = None
    hyperelastic: tuple[HyperelasticFit, ...] = ()
    sources: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    notes: str = ""

    @property
    def fit_models(self) -> tuple[str, ...]:
        return tuple(f.model for f in self.hyperelastic)

    def fit(self, model: str) -> HyperelasticFit:
        """The fit for ``model`` (``"neo-hookean"``, ``"yeoh"``, ...); case and '_' tolerant."""
        wanted = _normalize(model)
        for f in self.hyperelastic:
            if f.model == wanted:
                return f
        available = ", ".join(self.fit_models) or "none"
        raise ValidationError(
            f"material '{self.key}' has no {model!r} hyperelastic fit"
            f"{did_you_mean(wanted, self.fit_models)}; available: {available}",
            parameter=f"{self.key}.hyperelastic",
            value=model,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; ``parse_materials`` accepts it back (see ``_material_from_mapping``)."""
        out: dict[str, Any] = {"key": self.key, "name": self.name, "kind": self.kind}
        for name in _FIELDS:
            if name in out or name in ("hyperelastic", "sources", "notes"):
                continue
            value = getattr(self, name)
            if value is not None:
                out[name] = list(value) if name == "mix_ratio_by_mass" else value
        if self.notes:
            out["notes"] = self.notes
        out["hyperelastic"] = [f.to_dict() for f in self.hyperelastic]
        out["sources"] = dict(self.sources)
        return out


# --------------------------------------------------------------------------------------------
# loading and validation


def _fail(key: str, fld: str, message: str, value: object = None) -> ValidationError:
    return ValidationError(
        f"materials database: material '{key}', field '{fld}': {message}",
        parameter=f"{key}.{fld}",
        value=value,
    )


def _number(key: str, fld: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(key, fld, f"expected a number, got {value!r}", value)
    out = float(value)
    if not math.isfinite(out):
        raise _fail(key, fld, f"must be finite, got {value!r}", value)
    return out


def _expand(key: str, where: str, text: str, references: Mapping[str, str]) -> str:
    """Replace each ``[TAG]`` by its citation from the ``[references]`` table."""

    def sub(match: re.Match[str]) -> str:
        tag = match.group(1)
        if tag not in references:
            hint = did_you_mean(tag, references)
            raise _fail(key, where, f"cites unknown reference [{tag}]{hint}", tag)
        return references[tag]

    return _TAG_RE.sub(sub, text.strip())


def _parse_fit(key: str, index: int, raw: object, references: Mapping[str, str]) -> HyperelasticFit:
    where = f"hyperelastic[{index}]"
    if not isinstance(raw, Mapping):
        raise _fail(key, where, "expected a table with model, coefficients and source", raw)
    unknown = set(raw) - _FIT_KEYS
    if unknown:
        bad = sorted(unknown)[0]
        raise _fail(key, f"{where}.{bad}", f"unknown field{did_you_mean(bad, _FIT_KEYS)}", bad)
    model = raw.get("model")
    if model not in FIT_MODELS:
        raise _fail(key, f"{where}.model", f"must be one of {', '.join(FIT_MODELS)}", model)
    source = raw.get("source")
    if not isinstance(source, str) or not source.strip():
        raise _fail(key, f"{where}.source", "every hyperelastic fit needs a source", source)
    coeffs_raw = raw.get("coefficients")
    if not isinstance(coeffs_raw, Mapping) or not coeffs_raw:
        raise _fail(key, f"{where}.coefficients", "expected a non-empty table", coeffs_raw)
    coeffs = {str(k): _number(key, f"{where}.coefficients.{k}", v) for k, v in coeffs_raw.items()}
    names = set(coeffs)
    if model == "ogden":
        indices = set()
        for name in names:
            match = _OGDEN_RE.match(name)
            if match is None:
                raise _fail(key, f"{where}.coefficients.{name}", "Ogden terms are mu<i>, alpha<i>")
            indices.add(int(match.group(2)))
        n = max(indices)
        expected = {f"{p}{i}" for i in range(1, n + 1) for p in ("mu", "alpha")}
        if names != expected:
            missing = ", ".join(sorted(expected - names))
            raise _fail(key, f"{where}.coefficients", f"Ogden terms incomplete: missing {missing}")
    else:
        required, allowed = _FIT_COEFFS[model]
        if not required <= names or not names <= allowed:
            raise _fail(
                key,
                f"{where}.coefficients",
                f"{model} takes {', '.join(sorted(allowed))} (required: "
                f"{', '.join(sorted(required))}); got {', '.join(sorted(names))}",
            )
    source = _expand(key, f"{where}.source", source, references)
    fit = HyperelasticFit(model, MappingProxyType(coeffs), source, None)
    if "max_strain" in raw:
        max_strain = _number(key, f"{where}.max_strain", raw["max_strain"])
        if max_strain <= 0:
            raise _fail(key, f"{where}.max_strain", "must be > 0", max_strain)
        fit = HyperelasticFit(model, fit.coefficients, fit.source, max_strain)
    if fit.shear_modulus_pa <= 0:
        raise _fail(key, where, f"implies a non-positive shear modulus {fit.shear_modulus_pa} Pa")
    return fit


def _parse_sources(key: str, raw: object, references: Mapping[str, str]) -> dict[str, str]:
    if not isinstance(raw, Mapping):
        raise _fail(key, "sources", "expected a table mapping field names to citations", raw)
    out: dict[str, str] = {}
    for group, citation in raw.items():
        if not isinstance(citation, str) or not citation.strip():
            raise _fail(key, f"sources.{group}", "citation must be a non-empty string", citation)
        for name in (part.strip() for part in str(group).split(",")):
            if name not in _FIELDS or name in ("hyperelastic", "sources"):
                hint = did_you_mean(name, _FIELDS)
                raise _fail(key, f"sources.{name}", f"source for an unknown field{hint}", name)
            out[name] = _expand(key, f"sources.{name}", citation, references)
    return out


def _material_from_mapping(
    key: str, raw: Mapping[str, Any], references: Mapping[str, str] | None = None
) -> Material:
    """Validate one material table (TOML or ``Material.to_dict()`` output) into a Material."""
    if not _KEY_RE.match(key):
        raise _fail(key, "key", "keys are lower-case words joined by '-'", key)
    data = {k: v for k, v in raw.items() if k != "key"}
    if "key" in raw and raw["key"] != key:
        raise _fail(key, "key", f"table key and 'key' field disagree ({raw['key']!r})")
    for name in data:
        if name not in _FIELDS:
            raise _fail(key, name, f"unknown field{did_you_mean(name, _FIELDS)}", name)
    for name in ("name", "kind", "density_kg_m3"):
        if name not in data:
            raise _fail(key, name, "is required")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise _fail(key, "name", "must be a non-empty string", name)
    kind = data["kind"]
    if kind not in KINDS:
        raise _fail(key, "kind", f"must be one of {', '.join(KINDS)}", kind)

    refs: Mapping[str, str] = references or {}
    sources = _parse_sources(key, data.get("sources", {}), refs)
    values: dict[str, Any] = {}
    for fld, numeric in _FIELDS.items():
        if not numeric or fld not in data:
            continue
        if fld == "mix_ratio_by_mass":
            ratio = data[fld]
            if not isinstance(ratio, list | tuple) or len(ratio) != 2:
                raise _fail(key, fld, "expected [A, B]", ratio)
            a, b = (_number(key, fld, v) for v in ratio)
            if a <= 0 or b <= 0:
                raise _fail(key, fld, "both parts must be > 0", ratio)
            values[fld] = (a, b)
        else:
            values[fld] = _number(key, fld, data[fld])
            if fld in _POSITIVE and values[fld] <= 0:
                raise _fail(key, fld, "must be > 0", values[fld])
        if fld not in sources:
            raise _fail(key, fld, "has no entry in the material's sources table")
    for fld in sources:
        if fld not in values and data.get(fld) is None:
            raise _fail(key, f"sources.{fld}", "cites a field the material does not set")

    basis = data.get("mix_ratio_basis")
    if basis is not None and basis not in MIX_RATIO_BASES:
        raise _fail(key, "mix_ratio_basis", f"must be one of {', '.join(MIX_RATIO_BASES)}", basis)
    if basis is not None and "mix_ratio_by_mass" not in values:
        raise _fail(key, "mix_ratio_basis", "needs a mix_ratio_by_mass", basis)
    shore = data.get("shore")
    if shore is not None and (not isinstance(shore, str) or not _SHORE_RE.match(shore)):
        raise _fail(key, "shore", "expected e.g. '00-30', '15A' or '80D'", shore)
    melt, pour = values.get("melt_temperature_c"), values.get("pour_temperature_c")
    if melt is not None and pour is not None and pour <= melt:
        raise _fail(key, "pour_temperature_c", f"{pour} degC is not above the melt {melt} degC")

    fits_raw = data.get("hyperelastic", [])
    if not isinstance(fits_raw, list | tuple):
        raise _fail(key, "hyperelastic", "expected an array of tables", fits_raw)
    fits = tuple(_parse_fit(key, i, f, refs) for i, f in enumerate(fits_raw))
    models = [f.model for f in fits]
    if len(set(models)) != len(models):
        raise _fail(key, "hyperelastic", f"duplicate models {models}")
    if kind == "elastomer" and "neo-hookean" not in models:
        raise _fail(key, "hyperelastic", "every elastomer needs at least a neo-hookean fit")

    notes = data.get("notes", "")
    if not isinstance(notes, str):
        raise _fail(key, "notes", "must be a string", notes)
    return Material(
        key=key,
        name=name.strip(),
        kind=kind,
        shore=shore,
        mix_ratio_basis=basis,
        hyperelastic=fits,
        sources=MappingProxyType(sources),
        notes=notes.strip(),
        **values,
    )


def parse_materials(text: str, *, origin: str = "<string>") -> tuple[Material, ...]:
    """Parse and validate a materials TOML document; materials sorted by key."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{origin}: not valid TOML: {exc}", parameter="materials") from exc
    unknown = set(doc) - {"format", "references", "materials"}
    if unknown:
        raise ValidationError(
            f"{origin}: unknown top-level entries {sorted(unknown)}", parameter="materials"
        )
    if doc.get("format", 1) != 1:
        raise ValidationError(f"{origin}: unsupported format {doc['format']!r}", parameter="format")
    table = doc.get("materials")
    if not isinstance(table, Mapping) or not table:
        raise ValidationError(f"{origin}: no [materials.<key>] tables", parameter="materials")
    references = doc.get("references", {})
    if not isinstance(references, Mapping) or not all(
        isinstance(v, str) and v.strip() for v in references.values()
    ):
        raise ValidationError(f"{origin}: [references] maps TAG = citation", parameter="references")
    materials = []
    for key in sorted(table):
        raw = table[key]
        if not isinstance(raw, Mapping):
            raise _fail(key, "", "expected a table")
        materials.append(_material_from_mapping(key, raw, references))
    names: dict[str, str] = {}
    for m in materials:
        for alias in {m.key, _normalize(m.name)}:
            if names.setdefault(alias, m.key) != m.key:
                raise _fail(m.key, "name", f"'{alias}' also names '{names[alias]}'")
    logger.debug("loaded %d materials from %s", len(materials), origin)
    return tuple(materials)


@functools.cache
def all_materials() -> tuple[Material, ...]:
    """Every material of the bundled database, sorted by key (loaded and validated once)."""
    path = resources.files("fabkit") / "data" / "materials.toml"
    return parse_materials(path.read_text(encoding="utf-8"), origin="fabkit/data/materials.toml")


@functools.cache
def _index() -> Mapping[str, Material]:
    out: dict[str, Material] = {}
    for m in all_materials():
        out[m.key] = m
        out.setdefault(_normalize(m.name), m)
    return MappingProxyType(out)


def get_material(name: str) -> Material:
    """Look a material up by key or display name (case, spaces and '_' tolerant)."""
    if not isinstance(name, str):
        raise ValidationError(
            f"material must be a name, got {type(name).__name__}", parameter="material", value=name
        )
    found = _index().get(_normalize(name))
    if found is not None:
        return found
    keys = [m.key for m in all_materials()]
    raise ValidationError(
        f"unknown material {name!r}{did_you_mean(_normalize(name), keys)}; "
        f"known: {', '.join(keys)}",
        parameter="material",
        value=name,
        hint="`fabkit materials list` shows every material",
    )


def mix_masses(material: Material, total_mass_kg: float) -> tuple[float, float]:
    """Split ``total_mass_kg`` of mixed material into (part A, part B) masses in kg."""
    if material.mix_ratio_by_mass is None:
        raise ValidationError(
            f"material '{material.key}' is not a two-part mix (no mix_ratio_by_mass)",
            parameter=f"{material.key}.mix_ratio_by_mass",
            value=None,
        )
    if isinstance(total_mass_kg, bool) or not isinstance(total_mass_kg, int | float):
        raise ValidationError(
            f"total_mass_kg must be a number, got {total_mass_kg!r}",
            parameter="total_mass_kg",
            value=total_mass_kg,
        )
    if not math.isfinite(total_mass_kg) or total_mass_kg <= 0:
        raise ValidationError(
            f"total_mass_kg = {total_mass_kg}: the mixed mass must be > 0 kg",
            parameter="total_mass_kg",
            value=total_mass_kg,
        )
    a, b = material.mix_ratio_by_mass
    part_a = total_mass_kg * a / (a + b)
    return part_a, total_mass_kg - part_a
