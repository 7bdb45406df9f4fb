import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fabkit.analysis.sweep import export_csv, pareto_front, run_sweep
from fabkit.analysis.sweep_spec import load_sweep, parse_sweep, point_key
from fabkit.analysis.sweep_store import ResultStore
from fabkit.errors import ExportError, SpecError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def small_spec(**axes):
    return parse_sweep(
        {
            "sweep": {"name": "t", "base": "ribbed", "seed": 3, "samples": 2},
            "axes": axes
            or {"channel_count": {"values": [5, 7]}, "rib_thickness": {"lhs": ["1.0mm", "2.0mm"]}},
            "metrics": {"names": ["chamber_volume_ml", "mass_g"]},
        }
    )


def test_expansion_grid_list_and_lhs():
    spec = small_spec(
        channel_count={"values": [5, 7, 9]},
        channel_width={"grid": ["2mm", "3mm", 3]},
        rib_thickness={"lhs": ["1.0mm", "2.0mm"]},
    )
    points = spec.points()
    assert len(points) == 3 * 3 * 2
    assert {p["channel_width"] for p in points} == {2.0, 2.5, 3.0}
    ribs = [p["rib_thickness"] for p in points]
    assert all(1.0 <= r <= 2.0 for r in ribs)
    assert spec.points() == points  # seeded, reproducible


def test_lhs_stratifies_each_axis():
    spec = parse_sweep(
        {
            "sweep": {"base": "ribbed", "samples": 10, "seed": 1},
            "axes": {"rib_thickness": {"lhs": ["1.0mm", "2.0mm"]}},
        }
    )
    values = sorted(p["rib_thickness"] for p in spec.points())
    # one sample in each tenth of the range
    assert [int((v - 1.0) * 10) for v in values] == list(range(10))


def test_point_keys_are_stable_and_distinct():
    a = point_key("ribbed", {"channel_count": 5, "rib_thickness": 1.5})
    b = point_key("ribbed", {"rib_thickness": 1.5, "channel_count": 5})
    c = point_key("ribbed", {"channel_count": 6, "rib_thickness": 1.5})
    assert a == b != c


def test_invalid_point_fails_before_any_work(tmp_path):
    spec = small_spec(channel_count={"values": [5, 100]})
    with pytest.raises(SpecError, match=r"sweep point 1 .*ribbed\.channel_count = 100"):
        run_sweep(spec, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            {"sweep": {"base": "ribbed"}, "axes": {"chanel_count": {"values": [3]}}},
            "did you mean 'channel_count'",
        ),
        (
            {
                "sweep": {"base": "ribbed"},
                "axes": {"channel_count": {"values": [3]}},
                "metrics": {"names": ["volume"]},
            },
            "unknown metric",
        ),
        (
            {"sweep": {"base": "ribbed"}, "axes": {"channel_count": {"range": [3]}}},
            "expected one of",
        ),
        ({"sweep": {"base": "ribbed"}, "axes": {}}, "no parameter"),
        ({"sweep": {"base": "ribbed"}, "axes": {"channel_count": {"lhs": [3, 9]}}}, "real-valued"),
    ],
)
def test_bad_specs(data, match):
    with pytest.raises(SpecError, match=match):
        parse_sweep(data).validate()


def test_run_store_resume_without_duplicates(tmp_path):
    spec = small_spec()
    out = tmp_path / "s"
    summary = run_sweep(spec, out)
    assert summary.evaluated == 4 and summary.failed == 0
    with pytest.raises(ExportError, match="--resume"):
        run_sweep(spec, out)
    again = run_sweep(spec, out, resume=True)
    assert again.evaluated == 0 and again.skipped == 4
    with ResultStore(out / "results.sqlite") as store:
        rows = store.results()
    assert len(rows) == 4 and len({r.key for r in rows}) == 4
    # metrics agree with building the design directly
    from fabkit.actuators.ribbed import RibbedParams, build

    r = rows[0]
    act = build(RibbedParams.from_mapping(r.params))
    assert r.metrics["chamber_volume_ml"] == pytest.approx(act.chamber_volume_ml["agonist"])
    csv = export_csv(out).read_text().splitlines()
    assert csv[0].startswith("key,index,status,channel_count,rib_thickness")
    assert len(csv) == 5


def test_two_workers_same_results(tmp_path):
    spec = small_spec()
    run_sweep(spec, tmp_path / "one")
    run_sweep(spec, tmp_path / "two", workers=2)
    with (
        ResultStore(tmp_path / "one" / "results.sqlite") as a,
        ResultStore(tmp_path / "two" / "results.sqlite") as b,
    ):
        ra = {r.key: r.metrics for r in a.results()}
        rb = {r.key: r.metrics for r in b.results()}
    assert ra == rb


def test_different_sweep_in_same_directory_is_refused(tmp_path):
    run_sweep(small_spec(), tmp_path / "s")
    other = small_spec(channel_count={"values": [6]})
    with pytest.raises(ExportError, match="different sweep"):
        run_sweep(other, tmp_path / "s", resume=True)


def test_pareto_front():
    pts = [(1, 5), (2, 4), (3, 6), (2, 2), (0, 1)]
    # maximise the first, minimise the second
    assert sorted(pareto_front(pts, (True, False))) == [2, 3, 4]
    assert sorted(pareto_front(pts, (True, True))) == [2]


@pytest.mark.slow
def test_killed_sweep_resumes_with_nothing_lost_or_duplicated(tmp_path):
    spec_path = tmp_path / "kill.toml"
    spec_path.write_text(
        '[sweep]\nname = "kill"\nbase = "ribbed"\n'
        "[axes]\nchannel_count = { values = [7, 8, 9, 10, 11, 12, 13] }\n"
        'channel_width = { grid = ["2.0mm", "3.0mm", 4] }\n'
    )
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "fabkit.cli.main",
        "sweep",
        str(spec_path),
        "--out",
        str(out),
        "--json",
        "--no-plot",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    db = out / "results.sqlite"
    deadline = time.monotonic() + 60
    rows = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with sqlite3.connect(db, timeout=5) as con:
                    rows = con.execute("SELECT COUNT(*) FROM points").fetchone()[0]
            except sqlite3.OperationalError:
                rows = 0
            if rows >= 3:
                break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be interrupted"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    with sqlite3.connect(db) as con:
        before = con.execute("SELECT COUNT(*) FROM points").fetchone()[0]
    assert 3 <= before < 28
    result = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["skipped"] == before and data["evaluated"] == 28 - before
    with sqlite3.connect(db) as con:
        keys = [r[0] for r in con.execute("SELECT key FROM points")]
    assert len(keys) == 28 == len(set(keys))


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        summary = run_sweep(small_spec(), tmp_path / "d", scheduler=cluster.scheduler_address)
    assert summary.evaluated == 4 and summary.failed == 0
    with ResultStore(tmp_path / "d" / "results.sqlite") as store:
        assert store.count() == 4


def test_an_unreachable_scheduler_is_named_and_leaves_nothing_to_resume(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import socket

    import fabkit.analysis.sweep as sweep_module
    from fabkit.errors import ValidationError

    with socket.socket() as sock:  # a port nothing listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    monkeypatch.setattr(sweep_module, "SCHEDULER_TIMEOUT_S", 1.0)
    address = f"tcp://127.0.0.1:{port}"
    with pytest.raises(ValidationError, match=r"scheduler = .*: cannot connect") as err:
        run_sweep(small_spec(), tmp_path / "d", scheduler=address)
    assert err.value.parameter == "scheduler" and err.value.value == address
    assert not (tmp_path / "d" / "results.sqlite").exists()


def test_example_spec_loads_and_validates():
    spec = load_sweep(EXAMPLES / "sweep_ribbed.toml")
    assert len(spec.validate()) == 27


def test_physics_metrics_from_the_fem_model(tmp_path):
    spec = parse_sweep(
        {
            "sweep": {"name": "fem", "base": "ribbed"},
            "axes": {"channel_width": {"values": ["2.0mm", "3.1mm"]}},
            "metrics": {"names": ["bend_angle_rad", "blocking_force_n"], "pressure": "30kPa"},
        }
    )
    run_sweep(spec, tmp_path / "f")
    with ResultStore(tmp_path / "f" / "results.sqlite") as store:
        rows = {r.params["channel_width"]: r.metrics for r in store.results()}
    # deeper channels have a larger end-wall area and lever arm: more bending, more force
    assert rows[3.1]["bend_angle_rad"] > rows[2.0]["bend_angle_rad"] > 0
    assert rows[3.1]["blocking_force_n"] > rows[2.0]["blocking_force_n"] > 0


def test_mold_material_metric_through_the_cli(tmp_path):
    from click.testing import CliRunner

    from fabkit.cli.main import cli

    spec = tmp_path / "molds.toml"
    spec.write_text(
        '[sweep]\nname = "m"\nbase = "pleated"\n'
        "[axes]\npleat_count = { values = [8, 10] }\n"
        '[metrics]\nnames = ["mold_material_volume_ml", "mass_g"]\n'
    )
    result = CliRunner().invoke(
        cli, ["sweep", str(spec), "--out", str(tmp_path / "o"), "--json", "--no-plot"]
    )
    assert result.exit_code == 0, result.output
    with ResultStore(tmp_path / "o" / "results.sqlite") as store:
        rows = store.results()
    assert all(r.status == "ok" and r.metrics["mold_material_volume_ml"] > 0 for r in rows)


def test_mold_metric_is_unknown_without_the_plugin():
    with pytest.raises(SpecError, match="unknown metric 'mold_material_volume_ml'"):
        parse_sweep(
            {
                "sweep": {"base": "pleated"},
                "axes": {"pleat_count": {"values": [8]}},
                "metrics": {"names": ["mold_material_volume_ml"]},
            }
        ).validate()


def test_resume_and_force_together_are_refused(tmp_path):
    from fabkit.errors import ValidationError

    with pytest.raises(ValidationError, match="pass one"):
        run_sweep(small_spec(), tmp_path / "s", resume=True, force=True)
    assert not (tmp_path / "s").exists()  # refused before any work


def test_a_results_file_that_is_not_a_database_is_named(tmp_path):
    out = tmp_path / "s"
    out.mkdir()
    (out / "results.sqlite").write_text("my notes, not a database\n" * 100)
    with pytest.raises(ExportError, match=r"results.sqlite: cannot open it as a sweep's results"):
        run_sweep(small_spec(), out, resume=True)
    summary = run_sweep(small_spec(), out, force=True)  # --force discards it
    assert summary.evaluated == 4


def test_a_sweep_that_stores_nothing_leaves_no_results_file(tmp_path, monkeypatch):
    """A run that fails before its first point (here: the evaluator raises) leaves no empty
    results.sqlite behind that the next run would have to be told to --resume."""
    import fabkit.analysis.sweep as sweep_module

    def broken(*args, **kwargs):
        raise OSError("scheduler unreachable")
        yield  # pragma: no cover

    monkeypatch.setattr(sweep_module, "_local", broken)
    out = tmp_path / "s"
    with pytest.raises(OSError, match="unreachable"):
        run_sweep(small_spec(), out)
    assert not (out / "results.sqlite").exists()
    assert not out.exists()  # nor the empty folder it made
    monkeypatch.undo()
    assert run_sweep(small_spec(), out).evaluated == 4  # no --resume needed


def _two_point_spec(tmp_path):
    """A two-point ribbed sweep spec file (channel_count 5 and 7, the chamber volume)."""
    spec = tmp_path / "t.toml"
    spec.write_text(
        '[sweep]\nname = "t"\nbase = "ribbed"\n'
        "[axes]\nchannel_count = { values = [5, 7] }\n"
        '[metrics]\nnames = ["chamber_volume_ml"]\n'
    )
    return spec


def test_cli_refuses_a_foreign_csv_or_plot_without_force(tmp_path):
    from click.testing import CliRunner

    from fabkit.cli.main import cli

    spec = _two_point_spec(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    (out / "results.csv").write_text("my own data\n")
    args = ["sweep", str(spec), "--out", str(out), "--no-plot"]
    refused = CliRunner().invoke(cli, args)
    assert refused.exit_code == 2 and "not this sweep's output" in refused.output
    assert (out / "results.csv").read_text() == "my own data\n"
    assert not (out / "results.sqlite").exists()
    forced = CliRunner().invoke(cli, [*args, "--force"])
    assert forced.exit_code == 0, forced.output
    assert (out / "results.csv").read_text().startswith("key,")
    # its own outputs are rewritten on --resume without --force
    again = CliRunner().invoke(cli, [*args, "--resume"])
    assert again.exit_code == 0, again.output


def test_cli_force_without_a_plot_removes_the_replaced_results_plot(tmp_path):
    """--force --no-plot left the old sweep.png beside the new results."""
    from click.testing import CliRunner

    from fabkit.cli.main import cli

    spec = _two_point_spec(tmp_path)
    out = tmp_path / "o"
    first = CliRunner().invoke(cli, ["sweep", str(spec), "--out", str(out)])
    assert first.exit_code == 0, first.output
    assert (out / "sweep.png").exists()
    again = CliRunner().invoke(cli, ["sweep", str(spec), "--out", str(out), "--force", "--no-plot"])
    assert again.exit_code == 0, again.output
    assert not (out / "sweep.png").exists() and (out / "results.csv").exists()
