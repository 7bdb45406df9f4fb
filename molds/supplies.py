"""The tools and supplies a mold set's steps call for, beyond its printed and listed parts.

Read off the steps themselves, so the list never names what no step uses and every step's
consumable is on it; the screws come from the mold features (the clamp ears' holes).
"""

from __future__ import annotations

from collections.abc import Sequence

from .base import MoldSet

#: ISO 273 medium clearance hole (mm) -> metric screw, for the clamp ears' screws.
CLEARANCE_HOLES_MM = {2.4: "M2", 2.9: "M2.5", 3.4: "M3", 4.5: "M4", 5.5: "M5", 6.6: "M6"}

#: (what a step says, what it needs), in the order a technician gathers them.
_NEEDS = (
    ("degas", "a vacuum chamber and pump, to degas each mixed rubber"),
    ("mold release", "mold release spray for silicone"),
    ("laser-cut", "a laser cutter for the sheet parts (outlines in the mold set's film/)"),
    ("sealant", "silicone sealant as glue and seal (the thesis: Dow Corning 732)"),
    ("modelling clay", "modelling clay"),
    ("needle", "a fine needle, to pierce the supply lines"),
    ("syringe", "a syringe for the hot wax, and a pot to melt it in"),
    ("oven", "an oven"),
    ("boiling water", "a pot of boiling water the cast fits in"),
    ("adhesive", "silicone sealant as glue and seal (the thesis: Dow Corning 732)"),
    ("glue", "silicone sealant as glue and seal (the thesis: Dow Corning 732)"),
    ("glue the feet", "cyanoacrylate glue for the printed feet (PLA on PLA)"),
    ("brushed", "a small brush"),
    ("silicone tubing", "silicone tubing, of the sizes the steps give"),
    ("silicone tubes", "silicone tubing, of the sizes the steps give"),
    ("silicone cord", "silicone cord, of the size the steps give"),
    ("self-priming pump", "the pump the actuator runs on, and a tank of water to prime it in"),
    ("blocks at least", "two blocks to stand the mold on, as tall as the steps say"),
)


def screw_name(hole_mm: float) -> str:
    """The metric screw a clearance hole of ``hole_mm`` takes (``"M3"``), or a description."""
    hole, name = min(CLEARANCE_HOLES_MM.items(), key=lambda kv: abs(kv[0] - hole_mm))
    return name if abs(hole - hole_mm) <= 0.15 else f"screws for {hole_mm:g} mm holes"


def supplies(ms: MoldSet, steps: Sequence[str], *, oven_c: float | None = None) -> tuple[str, ...]:
    """What the ``steps`` of ``ms`` need besides its parts: a scale and cups always, then each
    tool or consumable a step names; ``oven_c`` is the wax's melting point (the oven's least
    temperature)."""
    text = " ".join(steps).lower()
    out = ["a scale reading 0.1 g, mixing cups and stirrers"]
    for said, need in _NEEDS:
        if said in text:
            if said == "oven" and oven_c is not None:
                need = f"an oven that holds above {oven_c:g} degC"
            if need not in out:
                out.append(need)
    f = ms.features
    if "clamp the ears" in text and f.ear_length > 0:
        # one screw per ear pair, through both halves' ears and a nut (molds.features)
        grip = 2 * f.ear_thickness
        name = screw_name(f.screw_diameter)
        screws = f"{name} screws" if name in CLEARANCE_HOLES_MM.values() else name
        out.append(
            f"4 {screws}, at least {grip + 4:g} mm long, with nuts (the clamp ears, {grip:g} mm "
            "through both halves)"
        )
    return tuple(out)
