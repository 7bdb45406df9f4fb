import itertools

import numpy as np
import pytest

from fabkit.actuators.assembly import ArmParams, build_arm
from fabkit.errors import ValidationError
from fabkit.solid import Solid


@pytest.fixture(scope="module")
def arm():
    return build_arm(segments=24)


def test_default_is_the_thesis_arm(arm):
    assert arm.n == 6
    # 3.6.6: each cylindrical segment is 6.3 cm long
    np.testing.assert_allclose(arm.segment_lengths_mm, 63.0, atol=1e-9)
    assert arm.params.end_effector == "pleated-gripper"
    assert arm.half_width_mm == pytest.approx(33.5 / 2, abs=0.01)


def test_masses_come_from_the_designs(arm):
    seg = arm.segments[0]
    assert arm.segment_masses_g[0] == pytest.approx(seg.mass_g)
    assert arm.summary()["total_mass_g"] == pytest.approx(6 * seg.mass_g + arm.end_effector.mass_g)


def test_segments_are_placed_end_to_end_without_overlap(arm):
    solids = arm.placed_solids()
    per = [
        Solid.union_all([s for n, s, _ in solids if n.startswith(f"segment{i}-")])
        for i in range(1, 7)
    ]
    for a, b in itertools.pairwise(per):
        assert (a & b).volume < 1e-6
        assert b.bounds[0, 0] - a.bounds[1, 0] == pytest.approx(1.8, abs=1e-6)
    gripper = Solid.union_all([s for n, s, _ in solids if n.startswith("effector-")])
    assert (gripper & per[-1]).volume < 1e-6


@pytest.mark.parametrize("segment", ["cylindrical", "ribbed", "pleated"])
def test_every_segment_bends_in_the_arm_plane(segment):
    arm = build_arm(ArmParams(segment=segment, segment_count=2, end_effector="none"), segments=16)
    for seg, place in zip(arm.segments, arm.placements, strict=True):
        bend = place[:3, :3] @ np.asarray(seg.frames.bending_direction)
        np.testing.assert_allclose(bend, [0, -1, 0], atol=1e-12)


def test_hemisphere_end_effector():
    arm = build_arm(ArmParams(end_effector="hemisphere", segment_count=1), segments=24)
    assert arm.end_effector.check() == []
    roles = {p.role for p in arm.end_effector.parts}
    assert roles == {"soft-body", "film"}


def test_invalid_arm_params():
    with pytest.raises(ValidationError, match=r"arm\.end_effector"):
        ArmParams(end_effector="claw")


def test_arm_exports_as_an_assembly(tmp_path):
    import json

    from click.testing import CliRunner

    from fabkit.cli.main import cli
    from fabkit.meshio import load_mesh

    out = tmp_path / "arm"
    result = CliRunner().invoke(
        cli, ["arm", "export", "--segments", "2", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    names = [c["name"] for c in manifest["components"]]
    assert names == ["segment1", "segment2", "effector"]
    total = 0.0
    for c in manifest["components"]:
        mesh = load_mesh(out / c["file"], merge=True)
        assert mesh.is_watertight
        assert mesh.volume == pytest.approx(c["volume_mm3"], rel=1e-5)
        total += c["volume_mm3"]
    assembly = load_mesh(out / "arm.stl", merge=True)
    assert assembly.volume == pytest.approx(total, rel=1e-5)  # components do not overlap


def test_arm_export_has_no_curvature_limit_to_ignore(tmp_path):
    """Export writes geometry; the curvature limit belongs to the control model (arm show,
    plan, grasp), so export refuses it instead of silently dropping it."""
    from click.testing import CliRunner

    from fabkit.cli.main import cli

    out = tmp_path / "arm"
    args = ["arm", "export", "--segments", "2", "--out", str(out), "--q-limit", "45deg"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2 and "--q-limit" in result.output
    assert not out.exists()
