"""The SQLite store of a study: one file per study, resumable.

Table `meta` holds the study's identity (seed, methods, time limits, injections); a re-run must
match it. Table `scenarios` has one row per finished scenario — inputs (the scenario, as a
scenario-file dict), the flat record of results and timings (JSON) and a few key columns — and
`steps` one row per step of it; both are written in one transaction the moment the scenario
finishes. A re-run skips the scenarios present, so a killed run loses only the scenarios in
flight. Failed scenarios (exceptions) go to `errors` and are retried by the next run.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Iterable

__all__ = ["StudyStore", "StudyMismatch"]


class StudyMismatch(ValueError):
    """The database was made by a study with other settings."""


_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS scenarios (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    scenario TEXT NOT NULL,
    record TEXT NOT NULL,
    nc_satisfied INTEGER,
    surface_found INTEGER,
    pk_found INTEGER,
    rrt_survived INTEGER,
    total_ms REAL,
    worker TEXT,
    finished_at REAL NOT NULL,
    PRIMARY KEY (obstacle_count, idx)
);
CREATE TABLE IF NOT EXISTS steps (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    step TEXT NOT NULL,
    result TEXT NOT NULL,
    PRIMARY KEY (obstacle_count, idx, step)
);
CREATE TABLE IF NOT EXISTS errors (
    obstacle_count INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    message TEXT NOT NULL,
    at REAL NOT NULL
);
"""


def _flag(x) -> int | None:
    return None if x is None else int(bool(x))


class StudyStore:
    """The SQLite database of one study (see the module docstring). Single writer."""

    def __init__(self, path: str | Path, identity: dict | None = None) -> None:
        self.path = Path(path)
        if identity is None and not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no such study database")
        self.db = sqlite3.connect(str(self.path), timeout=30.0)
        try:
            self.db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise StudyMismatch(f"{self.path}: not a study database ({exc})") from None
        row = self.db.execute("SELECT value FROM meta WHERE key = 'identity'").fetchone()
        if row is None:
            if identity is None:
                raise StudyMismatch(f"{self.path}: not a study database (no identity)")
            with self.db:
                self.db.execute("INSERT INTO meta VALUES ('identity', ?)", (json.dumps(identity, sort_keys=True),))
            self.identity = identity
        else:
            stored = json.loads(row[0])
            if identity is not None and stored != json.loads(json.dumps(identity)):
                diff = sorted(k for k in set(stored) | set(identity) if stored.get(k) != json.loads(json.dumps(identity)).get(k))
                raise StudyMismatch(f"{self.path} holds a study with other settings ({', '.join(diff)}: "
                                    f"{', '.join(f'{k}={stored.get(k)!r}' for k in diff)}); use another --db or the same settings")
            self.identity = stored

    def close(self) -> None:
        self.db.close()

    def done(self) -> set[tuple[int, int]]:
        return {(int(c), int(k)) for c, k in self.db.execute("SELECT obstacle_count, idx FROM scenarios")}

    def add(self, rec: dict) -> None:
        """Commit one finished scenario (row + steps) in one transaction."""
        count, index = rec["count"], rec["index"]
        scenario = rec.pop("scenario")
        steps = rec.pop("steps", {})
        with self.db:
            cur = self.db.execute(
                "INSERT OR IGNORE INTO scenarios VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (count, index, json.dumps(scenario), json.dumps(rec), _flag(rec.get("nc_satisfied")),
                 _flag(rec.get("surface_found")), _flag(rec.get("pk_found")), _flag(rec.get("rrt_survived")),
                 rec.get("total_ms"), rec.get("worker"), time.time()))
            if cur.rowcount:
                self.db.executemany("INSERT OR REPLACE INTO steps VALUES (?, ?, ?, ?)",
                                    [(count, index, name, json.dumps(val)) for name, val in steps.items()])
                self.db.execute("DELETE FROM errors WHERE obstacle_count = ? AND idx = ?", (count, index))

    def add_error(self, count: int, index: int, message: str) -> None:
        with self.db:
            self.db.execute("INSERT INTO errors VALUES (?, ?, ?, ?)", (count, index, message, time.time()))

    def records(self, counts: Iterable[int] | None = None, per_count: int | None = None) -> list[dict]:
        """Finished records (ordered by count, index), optionally restricted to a study's tasks."""
        rows = self.db.execute("SELECT obstacle_count, idx, record FROM scenarios ORDER BY obstacle_count, idx").fetchall()
        wanted = None if counts is None else set(counts)
        out = []
        for c, k, text in rows:
            if (wanted is not None and c not in wanted) or (per_count is not None and k >= per_count):
                continue
            out.append(json.loads(text))
        return out

    def errors(self) -> list[tuple[int, int, str]]:
        return list(self.db.execute("SELECT obstacle_count, idx, message FROM errors"))
