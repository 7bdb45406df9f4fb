"""The main job, ``fabkit build``: a design in, its fabrication package out.

This module sits above every package (like the CLI): it resolves the design, generates the
actuator, checks it, makes and verifies the mold set of the design's casting process (thesis
3.3), computes the build sheet and writes the package. Stages (:data:`STAGES`) are named and
timed, progress goes through an optional callback, and the result is a :class:`BuildResult`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fabkit import __version__
from fabkit.errors import ValidationError
from fabkit.meshio import manifest_bytes, write_files
from fabkit.spec import Design

ProgressCallback = Callable[[str, int, int], None]


@dataclass(frozen=True)
class Warning_:
    """A structured warning: a stable code and a sentence."""

    code: str
    message: str


@dataclass
class BuildResult:
    """What a build produced: files (name -> sha256), stage timings (s), summary, warnings."""

    out_dir: Path
    design: Design
    files: dict[str, str] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    warnings: list[Warning_] = field(default_factory=list)
    process: str | None = None
    build_sheet: Any = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "out_dir": str(self.out_dir),
            "design": self.design.name,
            "morphology": self.design.morphology,
            "process": self.process,
            "files": self.files,
            "timings_s": self.timings,
            "summary": self.summary,
            "warnings": [w.__dict__ for w in self.warnings],
        }


#: The pipeline's stages, in order (the progress callback gets the index and this length).
STAGES = (
    "validate",
    "generate",
    "check and mesh",
    "molds",
    "verify",
    "printability",
    "mold files",
    "build sheet",
    "mold previews",
    "preview",
    "write",
)


def resolve_process(design: Design, actuator: Any) -> tuple[str | None, list[Warning_]]:
    """The casting process of ``design``: its own, else the first registered process that can
    make its morphology (an unavailable one is skipped with a warning). ``None`` (with a
    warning) when the design names none and has no chamber to cast around."""
    from fabkit.molds import REGISTRY, check_morphology

    if design.process is not None:
        check_morphology(design.process, design.morphology)
        return design.process, []
    if not actuator.chambers:
        return None, [
            Warning_(
                "no-molds",
                f"the {design.morphology} design has no chamber and names no process; "
                "no molds are made (it is printed or cut as is)",
            )
        ]
    warnings = []
    for proc in REGISTRY.values():
        if not proc.can_make(design.morphology):
            continue
        if proc.available:
            return proc.name, warnings
        warnings.append(
            Warning_(
                "process-unavailable",
                f"{proc.name} ({proc.section}) can make {design.morphology} designs but is not "
                "implemented in this version; trying the next registered process",
            )
        )
    raise ValidationError(
        f"no available casting process can make a {design.morphology} design",
        parameter="process",
        value=None,
    )


def build_design(
    design: Design,
    out_dir: str | Path,
    *,
    fmt: str = "stl",
    force: bool = False,
    features: Any = None,
    progress: ProgressCallback | None = None,
) -> BuildResult:
    """Generate, check and write the fabrication package of ``design`` into ``out_dir``:
    ``actuator/`` (parts, chambers, manifest), ``molds/`` (the verified mold set of the design's
    process, as ``fabkit mold export`` writes it), ``BUILD.md`` with its previews, and the
    summary files. ``features`` are the :class:`~fabkit.molds.features.MoldFeatures` (the
    design's ``[mold]`` table when None; given, they replace it, and ``design.toml`` records
    the ones that differ from the defaults). A failed mold check raises before anything is
    written."""
    from fabkit.actuators import get_morphology
    from fabkit.actuators.export import package_files, preview_png
    from fabkit.molds import buildsheet, get_process
    from fabkit.molds import export as mold_export

    result = BuildResult(Path(out_dir), design)
    files: dict[str, bytes] = {}
    state: dict[str, Any] = {}

    def run(name: str, work: Callable[[], None]) -> None:
        index = STAGES.index(name)
        if progress is not None:
            progress(name, index, len(STAGES))
        start = time.perf_counter()
        work()
        result.timings[name] = time.perf_counter() - start

    if features is not None:
        defaults = type(features)().to_dict()
        changed = {k: v for k, v in features.to_dict().items() if v != defaults[k]}
        design = dataclasses.replace(design, mold=changed)
        result.design = design

    def validate() -> None:
        state.update(params=design.params(), features=design.features())

    run("validate", validate)
    morph = get_morphology(design.morphology)
    run("generate", lambda: state.update(actuator=morph.build(state["params"])))

    def mesh() -> None:
        actuator_files, manifest = package_files(state["actuator"], fmt=fmt, prefix="actuator/")
        files.update(actuator_files)
        manifest["design"] = design.name
        files["actuator/manifest.json"] = manifest_bytes(manifest)

    run("check and mesh", mesh)
    actuator = state["actuator"]
    process, warnings = resolve_process(design, actuator)
    result.process = process
    result.warnings.extend(warnings)

    if process is not None:

        def molds() -> None:
            state["molds"] = get_process(process).make(actuator, state["features"])

        def verify() -> None:
            # every pour, later pours in molds of their own included (as `mold export`)
            report = mold_export.verify_pours(state["molds"], get_process(process))
            ms = state["molds"].with_report(report)
            ms.report.raise_for_failures(
                f"{design.name} ({design.morphology} by {process})", hint="nothing was written"
            )
            state["molds"] = ms
            for w in ms.report.warnings:
                result.warnings.append(Warning_(f"mold-{w['code']}", w["message"]))

        def printability() -> None:
            from fabkit.molds.printability import printability_warnings

            for w in printability_warnings(state["molds"]):
                result.warnings.append(Warning_(f"mold-{w['code']}", w["message"]))

        def mold_files() -> None:
            mfiles, manifest = mold_export.package_files(state["molds"])
            files.update({f"molds/{k}": v for k, v in mfiles.items()})
            files[f"molds/{mold_export.MANIFEST}"] = manifest_bytes(manifest)

        def sheet() -> None:
            s, sfiles = buildsheet.build_sheet_files(
                state["molds"], design_name=design.name, previews=False
            )
            result.build_sheet = s
            files.update(sfiles)
            files["build_sheet.json"] = manifest_bytes(s.to_dict())

        def previews() -> None:
            files.update(buildsheet.preview_pngs(state["molds"]))

        run("molds", molds)
        run("verify", verify)
        run("printability", printability)
        run("mold files", mold_files)
        run("build sheet", sheet)
        run("mold previews", previews)
    run("preview", lambda: files.update({"preview.png": preview_png(actuator)}))

    summary = actuator.summary()
    summary.pop("frames", None)
    summary["fabkit_version"] = __version__
    summary["design"] = design.name
    summary["process"] = process
    if result.build_sheet is not None:
        ms = state["molds"]
        bs = result.build_sheet
        summary["molds"] = {
            "parts": len(ms.parts),
            "checks_passed": ms.report.passed,
            "pours": [
                {"name": p.name, "material": p.material, "mix_total_g": p.mix_total_g}
                for p in bs.pours
            ],
            "print_volume_ml": bs.print_volume_ml,
            "print_mass_g": bs.print_mass_g,
        }
    table = actuator.table_box_estimate_ml
    for side, measured in actuator.chamber_volume_ml.items():
        if table and abs(measured - table) / table > 0.10:
            result.warnings.append(
                Warning_(
                    "volume-vs-table",
                    f"{side} chamber holds {measured:.3f} ml; the box estimate from these "
                    f"parameters, as Table 3.1 counts, is {table:.3f} ml (see docs/actuators.md)",
                )
            )
    result.summary = summary
    files["design.toml"] = _design_toml(design, process).encode()
    files["summary.json"] = manifest_bytes(summary)
    files["SUMMARY.md"] = _summary_markdown(design, summary).encode()

    def write() -> None:
        result.files.update(write_files(out_dir, files, force=force))

    run("write", write)
    return result


def _design_toml(design: Design, process: str | None) -> str:
    """The spec the package was made from, with the process that was used."""
    if design.process is None and process is not None:
        design = Design(
            design.name, design.morphology, design.values, process, design.source, mold=design.mold
        )
    return design.to_toml()


def _summary_markdown(design: Design, s: dict[str, Any]) -> str:
    dims = s["dimensions_mm"]
    lines = [
        f"# {design.name} ({s['morphology']})",
        "",
        "![preview](preview.png)",
        "",
        f"- outer dimensions: {dims['length']:.1f} x {dims['width']:.1f} x "
        f"{dims['thickness']:.1f} mm (length x width x thickness)",
        f"- mass: {s['mass_g']:.1f} g; thinnest wall: {s['min_wall_mm']:.2f} mm",
    ]
    if s.get("molds") is not None:
        m = s["molds"]
        lines.append(
            f"- made by {s['process']}: {m['parts']} mold-set parts in `molds/`, "
            f"{m['print_volume_ml']:.0f} ml to print; pours and steps in [BUILD.md](BUILD.md)"
        )
    for side, vol in s["chamber_volume_ml"].items():
        lines.append(
            f"- {side} chamber: {vol:.3f} ml (box estimate from these parameters, as Table 3.1 "
            f"counts: {s['table_box_estimate_ml']:.3f} ml)"
        )
    lines += ["", "| part | role | material | volume [mm^3] | mass [g] |", "|---|---|---|---|---|"]
    for p in s["parts"]:
        lines.append(
            f"| {p['name']} | {p['role']} | {p['material']} | {p['volume_mm3']:.1f} | "
            f"{p['mass_g']:.2f} |"
        )
    lines += ["", f"Made by fabkit {s['fabkit_version']}; parameters in `design.toml`.", ""]
    return "\n".join(lines)
