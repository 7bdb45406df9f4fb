"""``fabkit materials plot``: uniaxial stress-stretch curves of a material's hyperelastic fits."""

from __future__ import annotations

import click

from fabkit.cli.common import json_flag


@click.command("plot")
@click.argument("name")
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False),
    default=None,
    help="PNG file to write (default: <key>-fits.png).",
)
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
@json_flag("Print the file and the fits as JSON.")
def plot(name: str, out: str | None, force: bool, as_json: bool) -> None:
    """Plot every hyperelastic fit of material NAME with its tensile strength marked."""
    from fabkit.analysis.hyperelastic import fits_plot_png
    from fabkit.materials import get_material
    from fabkit.meshio import write_atomic

    material = get_material(name)
    path = out if out is not None else f"{material.key}-fits.png"
    write_atomic(path, fits_plot_png(material), force=force)
    if as_json:
        from fabkit.cli.output import emit_json

        emit_json(
            {
                "file": str(path),
                "material": material.key,
                "fits": [
                    {"model": f.model, "coefficients": dict(f.coefficients)}
                    for f in material.hyperelastic
                ],
                "tensile_strength_pa": material.tensile_strength_pa,
            }
        )
        return
    click.echo(path)
