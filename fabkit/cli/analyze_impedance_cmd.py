"""``fabkit analyze impedance``: segment stiffness and damping (thesis eq. 6.16-6.17)."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option, resolve_design, set_option, spec_option


@click.command("impedance")
@click.argument("morph", required=False)
@spec_option
@set_option
@json_option
def impedance(morph, spec_path, assignments, as_json) -> None:
    """Stiffness k, damping d and actuation gain of a constant-curvature segment."""
    from fabkit.actuators import get_morphology
    from fabkit.analysis.impedance import segment_impedance
    from fabkit.cli.output import emit_json, emit_table

    design = resolve_design(morph, spec_path, assignments)
    act = get_morphology(design.morphology).build(design.params())
    imp = segment_impedance(act)
    if as_json:
        emit_json(imp.to_dict())
        return
    rows = [
        ("length", f"{imp.length_m * 1e3:.1f} mm"),
        ("Delta_imp (half depth in the bending plane)", f"{imp.half_thickness_m * 1e3:.2f} mm"),
        ("width across the bending plane", f"{imp.width_m * 1e3:.1f} mm"),
        ("modulus", f"{imp.youngs_modulus_pa:.4g} Pa ({imp.material})"),
        ("k, eq. 6.16", f"{imp.stiffness_Nm_per_rad:.4g} N m/rad"),
        ("d, eq. 6.17", f"{imp.damping_Nms_per_rad:.4g} N m s/rad"),
        ("k, composite EI/L", f"{imp.beam_stiffness_Nm_per_rad:.4g} N m/rad"),
        ("d, composite", f"{imp.beam_damping_Nms_per_rad:.4g} N m s/rad"),
        ("damping time", f"{imp.damping_time_s:.3g} s ({imp.damping_source})"),
    ]
    for side, gain in imp.actuation_gain_Nm_per_Pa.items():
        rows.append((f"actuation gain ({side})", f"{gain:.4g} N m/Pa"))
    emit_table(rows, title=f"{imp.morphology}: segment impedance")
