"""SQLite result store for sweeps: one row per point, written in its own transaction.

An interrupted sweep loses at most the points in flight; ``INSERT OR IGNORE`` on the stable
point key means a resumed sweep never duplicates a row.
"""

from __future__ import annotations

import csv
import json
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS points (
    key TEXT PRIMARY KEY,
    idx INTEGER NOT NULL,
    params TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'invalid', 'error')),
    metrics TEXT NOT NULL,
    message TEXT,
    elapsed_s REAL NOT NULL
);
"""


@dataclass(frozen=True)
class PointResult:
    """The outcome of one sweep point."""

    key: str
    index: int
    params: dict[str, Any]
    status: str
    metrics: dict[str, float]
    message: str | None
    elapsed_s: float


class ResultStore:
    """A sweep's ``results.sqlite``."""

    def __init__(self, path: str | Path) -> None:
        from fabkit.errors import ExportError

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.executescript(_SCHEMA)
        except sqlite3.Error as exc:  # not a database, or a directory it cannot write
            raise ExportError(
                f"{self.path}: cannot open it as a sweep's results database ({exc})",
                hint="choose another --out, or --force to discard the file and restart",
            ) from exc

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_meta(self, key: str, value: str) -> None:
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    def get_meta(self, key: str) -> str | None:
        row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def done_keys(self) -> set[str]:
        return {r[0] for r in self._db.execute("SELECT key FROM points")}

    def add(self, result: PointResult) -> bool:
        """Store one result in its own transaction; False if the key was already stored."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            cur = self._db.execute(
                "INSERT OR IGNORE INTO points VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    result.key,
                    result.index,
                    json.dumps(result.params, sort_keys=True),
                    result.status,
                    json.dumps(result.metrics, sort_keys=True),
                    result.message,
                    result.elapsed_s,
                ),
            )
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        return cur.rowcount == 1

    def results(self) -> list[PointResult]:
        rows = self._db.execute(
            "SELECT key, idx, params, status, metrics, message, elapsed_s FROM points ORDER BY idx"
        )
        return [
            PointResult(k, i, json.loads(p), s, json.loads(m), msg, e)
            for k, i, p, s, m, msg, e in rows
        ]

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM points").fetchone()[0])


def write_csv(results: Iterable[PointResult], axes: list[str], metrics: list[str]) -> bytes:
    """CSV with key, index, status, the swept parameters and the metrics."""
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["key", "index", "status", *axes, *metrics, "message"])
    for r in results:
        writer.writerow(
            [
                r.key,
                r.index,
                r.status,
                *(r.params.get(a) for a in axes),
                *(r.metrics.get(m) for m in metrics),
                r.message or "",
            ]
        )
    return buffer.getvalue().encode()
