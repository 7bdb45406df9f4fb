"""The benchmark scripts still run (they are measurements, not tests, but a script that no longer
starts measures nothing): the mold benchmark on one morphology, refusals included."""

from __future__ import annotations

import importlib


def test_mold_benchmark_times_what_can_be_made_and_names_what_cannot(monkeypatch, capsys):
    bench = importlib.import_module("benchmarks.bench_molds")
    monkeypatch.setattr(bench, "CASES", ("ribbed",))
    monkeypatch.setattr(bench, "REPEATS", 1)
    bench.main()
    out = capsys.readouterr().out
    rows = {line.split()[1]: line for line in out.splitlines() if line.startswith("ribbed")}
    assert set(rows) == {"lamination", "lost-wax"}
    assert rows["lamination"].split()[-2] == "pass"
    assert "refused: chamber-agonist of this ribbed design has no port" in rows["lost-wax"]
