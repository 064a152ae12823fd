"""Every cycle of the service in an SQLite database (the embedded default): one row per look, filled in
with the first pick handed out (``NEXT``) and its outcome; a further pick of the same look adds a row.

Columns: ``id``, ``look_id``, ``t_unix`` (s), ``recipe``, ``status`` (``object_found``, ``no_objects``,
``bin_empty``, ``capture_failed``), ``candidate`` (JSON, or NULL), ``outcome`` (``ok``, ``fail`` or NULL
until the robot reports), ``reason``, ``capture_ms``, ``perception_ms``, ``plan_ms``, ``snapshot`` (the
folder, or NULL). The database runs in WAL mode with ``synchronous=FULL``: a row committed before a kill is
there after it. The dashboard, the statistics endpoint and ``binpick stats`` read it.
"""

from __future__ import annotations

import json
import sqlite3
import statistics
import threading
import time
from pathlib import Path

from binpick.errors import ConfigError

__all__ = ["CycleDB", "read_statistics"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS cycles (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    look_id INTEGER NOT NULL,
    t_unix REAL NOT NULL,
    recipe TEXT NOT NULL,
    status TEXT NOT NULL,
    candidate TEXT,
    outcome TEXT,
    reason TEXT,
    capture_ms REAL,
    perception_ms REAL,
    plan_ms REAL,
    snapshot TEXT
);
CREATE INDEX IF NOT EXISTS cycles_look ON cycles(look_id);
"""


class CycleDB:
    """The service's cycle records (thread-safe: one connection behind a lock)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None, timeout=10)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as e:
            raise ConfigError(f"cycle database {self.path} cannot be opened ({e}); move it away to start a new one") \
                from None
        self._lock = threading.Lock()

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _write(self, sql: str, params: tuple) -> int:
        with self._lock:
            cur = self._db.execute(sql, params)
            return int(cur.lastrowid or 0)

    def add(self, look_id: int, recipe: str, status: str, candidate: dict | None = None,
            capture_ms: float | None = None, perception_ms: float | None = None, plan_ms: float | None = None,
            snapshot: str | None = None) -> int:
        """Insert one cycle row; returns its id."""
        return self._write(
            "INSERT INTO cycles (look_id, t_unix, recipe, status, candidate, capture_ms, perception_ms, plan_ms, "
            "snapshot) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (look_id, time.time(), recipe, status, None if candidate is None else json.dumps(candidate),
             capture_ms, perception_ms, plan_ms, snapshot))

    def set_candidate(self, row_id: int, candidate: dict, plan_ms: float | None) -> None:
        """Fill in the candidate handed out for a look's row."""
        self._write("UPDATE cycles SET candidate = ?, plan_ms = ? WHERE id = ?", (json.dumps(candidate), plan_ms, row_id))

    def set_outcome(self, row_id: int, ok: bool, reason: str) -> None:
        self._write("UPDATE cycles SET outcome = ?, reason = ? WHERE id = ?", ("ok" if ok else "fail", reason, row_id))

    def history(self, limit: int = 50) -> list[dict]:
        """The newest ``limit`` rows, newest first, as dicts (``candidate`` parsed)."""
        with self._lock:
            cur = self._db.execute("SELECT * FROM cycles ORDER BY id DESC LIMIT ?", (int(limit),))
            names = [d[0] for d in cur.description]
            rows = [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
        for r in rows:
            r["candidate"] = json.loads(r["candidate"]) if r["candidate"] else None
        return rows

    def statistics(self) -> dict:
        with self._lock:
            return _statistics(self._db)


def _statistics(db: sqlite3.Connection) -> dict:
    by_status = dict(db.execute("SELECT status, COUNT(*) FROM cycles GROUP BY status").fetchall())
    ok = db.execute("SELECT COUNT(*) FROM cycles WHERE outcome = 'ok'").fetchone()[0]
    fail = db.execute("SELECT COUNT(*) FROM cycles WHERE outcome = 'fail'").fetchone()[0]
    looks = db.execute("SELECT COUNT(DISTINCT look_id) FROM cycles").fetchone()[0]
    perception = [r[0] for r in db.execute(
        "SELECT MAX(perception_ms) FROM cycles WHERE perception_ms IS NOT NULL GROUP BY look_id").fetchall()]
    reasons = dict(db.execute("SELECT reason, COUNT(*) FROM cycles WHERE outcome = 'fail' GROUP BY reason"))
    return {"looks": looks, "picks_reported": ok + fail, "picked": ok, "failed": fail,
            "success_rate": (ok / (ok + fail)) if ok + fail else None, "by_status": by_status,
            "failure_reasons": reasons,
            "perception_ms_median": round(statistics.median(perception), 2) if perception else None}


def read_statistics(path: Path) -> dict:
    """The statistics of a cycle database on disk (read-only), for ``binpick stats``."""
    if not Path(path).is_file():
        raise ConfigError(f"cycle database {path} does not exist; the service writes it under its run folder")
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            return _statistics(db)
        finally:
            db.close()
    except sqlite3.DatabaseError as e:
        raise ConfigError(f"cycle database {path} cannot be read ({e})") from None
