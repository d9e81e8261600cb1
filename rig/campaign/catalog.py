"""``DIR/catalog.sqlite``: an index of the folder's recordings, rebuilt from them at will.

The recordings are the truth; the catalog only answers questions about them fast. It is SQLite
(the standard library) in WAL mode, so a reader never waits for a writer and two processes that
write to it (a campaign, `hwm catalog --add`) take turns under SQLite's own lock. Tables:

- ``runs``: one row per recording: ``file`` (its name in the folder), ``campaign``,
  ``run_name``, ``run_index``, ``dampers``, ``theta_d_deg``, ``instrumented`` (which dampers
  carry a cell, e.g. ``R1L1L2``), ``started_utc``, ``seconds``, ``sample_rate_hz``, ``device``,
  ``source``, ``simulated``, ``operator``, ``notes``, ``profile``, ``max_rpm``, ``complete``
  (closed cleanly with every sample its run asked for), ``counted`` (complete and not set aside:
  the run's result), ``set_aside`` (``cut`` or ``earlier`` for ``<run>.cut-N.h5`` /
  ``<run>.earlier-N.h5``), ``problem`` (why it could not be read or replayed), and the file's
  size and modification time, by which a changed file is noticed and indexed again.
- ``holds``: one row per steady hold (the comparison's holds, ``rig.analysis.holds.find_holds``):
  ``file``, ``hold`` (1, 2, … in the run's order), ``speed_rpm``, ``start_s``, ``end_s``,
  ``revolutions``, ``amplitude_x_measured_mm``, ``amplitude_x_model_mm``,
  ``amplitude_y_measured_mm``, ``amplitude_y_model_mm``, ``energy_per_rev_measured_j``,
  ``energy_per_rev_model_j``.
- ``hold_cells``: each load cell's amplitude in each hold: ``file``, ``hold``, ``channel``,
  ``kind`` (spring or damper), ``amplitude_measured_n``, ``amplitude_model_n`` (a table of its
  own, as the cells are the rig file's).
- ``hold_drift``: the drift test's figures of each hold (docs/session.md, "Drift"), read from
  the recording's own drift table (``/result/drift``): ``file``, ``hold``, ``figure``
  (``damper_r1.force``, ``damper_l1+damper_l2.phase``, ``energy``, ``orbit``, …), ``mean_pct``
  (the residual against the fitted model, mean over the hold), ``scatter_pct``, ``revolutions``,
  ``shift_pct`` and ``since_s`` (the change the test decided on and when it began; NULL where it
  did not decide). A drift hold belongs to the catalog's hold its revolutions overlap most; a run
  that did not watch drift (no fitted model) has none.
- ``meta``: ``schema_version`` (2: the drift figures; a catalog of schema 1 is rebuilt).

A hold's figures come from the run's session when the campaign indexes its own run, and from a
replay of the recording otherwise (``rig.replay``: on a recording of the session the replay
repeats the live run's arithmetic, so both give the same rows). A catalog that is not one
(damaged, not SQLite) or that a newer hwm-rig wrote is set aside as ``catalog.sqlite.damaged-N``
or ``catalog.sqlite.newer-N`` (kept, never trusted) and rebuilt; an older one is rebuilt; every
open checks the folder's files against the rows and indexes what changed.
"""

from __future__ import annotations

import os
import sqlite3
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rig.analysis.holds import Hold
from rig.campaign.catalog_rows import (
    HOLD_FIGURES,
    attach_drift,
    hold_rows,
    properties_of,
    recorded_drift,
    replayed_holds,
    run_row,
)
from rig.campaign.folder import (
    CATALOG_NAME,
    RecordingInfo,
    recording_info,
    recordings_in,
    set_aside_name,
)

SCHEMA_VERSION = 2
# A hold is at a speed asked for when within this much of it (the drive's own scatter and the
# hold's median are well inside): 2 %, at least 5 rpm.
RPM_TOLERANCE = 0.02
RPM_TOLERANCE_FLOOR = 5.0
THETA_TOLERANCE_DEG = 0.05
BUSY_TIMEOUT_S = 30.0

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
    file TEXT PRIMARY KEY,
    campaign TEXT NOT NULL,
    run_name TEXT NOT NULL,
    run_index INTEGER,
    dampers TEXT NOT NULL,
    theta_d_deg REAL,
    instrumented TEXT NOT NULL,
    started_utc TEXT NOT NULL,
    seconds REAL,
    sample_rate_hz REAL,
    device TEXT NOT NULL,
    source TEXT NOT NULL,
    simulated INTEGER NOT NULL,
    operator TEXT NOT NULL,
    notes TEXT NOT NULL,
    profile TEXT NOT NULL,
    max_rpm REAL,
    complete INTEGER NOT NULL,
    counted INTEGER NOT NULL,
    set_aside TEXT NOT NULL,
    problem TEXT NOT NULL,
    file_bytes INTEGER NOT NULL,
    file_mtime_ns INTEGER NOT NULL
);
CREATE TABLE holds (
    file TEXT NOT NULL REFERENCES runs(file) ON DELETE CASCADE ON UPDATE CASCADE,
    hold INTEGER NOT NULL,
    speed_rpm REAL NOT NULL,
    start_s REAL NOT NULL,
    end_s REAL NOT NULL,
    revolutions INTEGER NOT NULL,
    amplitude_x_measured_mm REAL,
    amplitude_x_model_mm REAL,
    amplitude_y_measured_mm REAL,
    amplitude_y_model_mm REAL,
    energy_per_rev_measured_j REAL,
    energy_per_rev_model_j REAL,
    PRIMARY KEY (file, hold)
);
CREATE TABLE hold_cells (
    file TEXT NOT NULL,
    hold INTEGER NOT NULL,
    channel TEXT NOT NULL,
    kind TEXT NOT NULL,
    amplitude_measured_n REAL,
    amplitude_model_n REAL,
    PRIMARY KEY (file, hold, channel),
    FOREIGN KEY (file, hold) REFERENCES holds(file, hold) ON DELETE CASCADE ON UPDATE CASCADE
);
CREATE TABLE hold_drift (
    file TEXT NOT NULL,
    hold INTEGER NOT NULL,
    figure TEXT NOT NULL,
    mean_pct REAL,
    scatter_pct REAL,
    revolutions INTEGER,
    shift_pct REAL,
    since_s REAL,
    PRIMARY KEY (file, hold, figure),
    FOREIGN KEY (file, hold) REFERENCES holds(file, hold) ON DELETE CASCADE ON UPDATE CASCADE
);
"""

RUN_COLUMNS = (
    "file",
    "campaign",
    "run_name",
    "run_index",
    "dampers",
    "theta_d_deg",
    "instrumented",
    "started_utc",
    "seconds",
    "sample_rate_hz",
    "device",
    "source",
    "simulated",
    "operator",
    "notes",
    "profile",
    "max_rpm",
    "complete",
    "counted",
    "set_aside",
    "problem",
    "file_bytes",
    "file_mtime_ns",
)
HOLD_COLUMNS = (
    "hold",
    "speed_rpm",
    "start_s",
    "end_s",
    "revolutions",
    *HOLD_FIGURES,
)
CELL_COLUMNS = ("channel", "kind", "amplitude_measured_n", "amplitude_model_n")
DRIFT_COLUMNS = ("figure", "mean_pct", "scatter_pct", "revolutions", "shift_pct", "since_s")


class CatalogError(ValueError):
    """The catalog cannot be opened or written; the message names it and says why."""


@dataclass(frozen=True, slots=True)
class Query:
    """Which runs to list: all of them, or those of a configuration, an angle, a speed."""

    dampers: str | None = None
    theta_d_deg: float | None = None
    rpm: float | None = None
    counted_only: bool = False


class Catalog:
    """The catalog of one folder (see the module doc). Every method opens and closes its own
    connection: nothing is held between calls, so a campaign and a `hwm catalog` take turns."""

    def __init__(self, folder: Path, *, notify: Callable[[str], None] = lambda _: None) -> None:
        self.folder = folder
        self.path = folder / CATALOG_NAME
        self.notify = notify

    # -- connection ---------------------------------------------------------------------------

    def _connect(self) -> sqlite3.Connection:
        try:
            db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_S, isolation_level=None)
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be opened ({error})") from None
        db.row_factory = sqlite3.Row
        db.execute("PRAGMA foreign_keys = ON")
        return db

    def _set_aside(self, why: str) -> Path:
        n = 1
        while (target := self.path.with_name(f"{CATALOG_NAME}.{why}-{n}")).exists():
            n += 1
        for suffix in ("-wal", "-shm"):
            side = self.path.with_name(CATALOG_NAME + suffix)
            if side.exists():
                os.replace(side, target.with_name(target.name + suffix))
        os.replace(self.path, target)
        return target

    def _version(self) -> int | None:
        """The stored schema version; None if the file is no catalog (damaged, not SQLite)."""
        db = self._connect()
        try:
            row = db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                return None
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
            if not {"runs", "holds", "hold_cells", "meta"} <= tables:
                return None
            if db.execute("PRAGMA quick_check").fetchone()[0] != "ok":
                return None
            return int(row[0])
        except (sqlite3.DatabaseError, ValueError):
            return None
        finally:
            db.close()

    def _create(self) -> None:
        db = self._connect()
        try:
            db.execute("PRAGMA journal_mode = WAL")
            db.execute("BEGIN IMMEDIATE")
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)
            db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            db.execute("COMMIT")
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be written ({error})") from None
        finally:
            db.close()

    def ensure(self) -> None:
        """A catalog of this version at ``path``: made when missing; a damaged, newer or older
        one set aside or rebuilt (said through ``notify``)."""
        if not self.path.exists():
            self._create()
            return
        version = self._version()
        if version == SCHEMA_VERSION:
            return
        if version is None or version > SCHEMA_VERSION:
            why = "damaged" if version is None else "newer"
            what = (
                "is damaged or not a catalog"
                if version is None
                else f"was written by a newer hwm-rig (schema {version}, this one reads "
                f"{SCHEMA_VERSION})"
            )
            try:
                moved = self._set_aside(why)
            except OSError as error:
                raise CatalogError(
                    f"{self.path} {what} and cannot be set aside ({error})"
                ) from None
            self.notify(f"{self.path} {what}: kept as {moved.name}, rebuilt from the recordings")
        else:
            self.notify(f"{self.path} is of schema {version}: rebuilt from the recordings")
            self.path.unlink()
            for suffix in ("-wal", "-shm"):
                self.path.with_name(CATALOG_NAME + suffix).unlink(missing_ok=True)
        self._create()

    # -- indexing -----------------------------------------------------------------------------

    def _rows_of(
        self, path: Path, holds: Sequence[Hold] | None
    ) -> tuple[dict[str, Any], list[tuple[dict[str, Any], list[dict[str, Any]]]]]:
        info = recording_info(path)
        props = properties_of(path)
        if info.whole and holds is None:
            try:
                holds = replayed_holds(path)
            except ValueError as error:  # ReplayError and ConfigError are ValueErrors
                info = RecordingInfo(**{**_fields(info), "problem": " ".join(str(error).split())})
                holds = ()
        rows = hold_rows(holds or ())
        if info.whole and rows:
            attach_drift(rows, recorded_drift(path))
        return run_row(self.folder, info, props), rows

    def add(
        self, paths: Iterable[Path], holds: Mapping[Path, Sequence[Hold]] | None = None
    ) -> list[str]:
        """Index (or index again) these recordings of the folder; their names."""
        self.ensure()
        rows = [self._rows_of(p, (holds or {}).get(p)) for p in paths]
        self._write(rows)
        return [run["file"] for run, _ in rows]

    def _write(
        self,
        rows: Sequence[tuple[dict[str, Any], list[tuple[dict[str, Any], list[dict[str, Any]]]]]],
        *,
        replace_all: bool = False,
    ) -> None:
        db = self._connect()
        try:
            db.execute("BEGIN IMMEDIATE")
            if replace_all:
                db.execute("DELETE FROM runs")
            for run, holds in rows:
                db.execute("DELETE FROM runs WHERE file = ?", (run["file"],))
                db.execute(
                    f"INSERT INTO runs ({', '.join(RUN_COLUMNS)}) VALUES "
                    f"({', '.join('?' * len(RUN_COLUMNS))})",
                    [run[c] for c in RUN_COLUMNS],
                )
                for hold, cells in holds:
                    db.execute(
                        f"INSERT INTO holds (file, {', '.join(HOLD_COLUMNS)}) VALUES "
                        f"({', '.join('?' * (len(HOLD_COLUMNS) + 1))})",
                        [run["file"], *(hold[c] for c in HOLD_COLUMNS)],
                    )
                    for cell in cells:
                        db.execute(
                            f"INSERT INTO hold_cells (file, hold, {', '.join(CELL_COLUMNS)}) "
                            f"VALUES ({', '.join('?' * (len(CELL_COLUMNS) + 2))})",
                            [run["file"], hold["hold"], *(cell[c] for c in CELL_COLUMNS)],
                        )
                    for figure in hold.get("drift", ()):
                        db.execute(
                            f"INSERT INTO hold_drift (file, hold, {', '.join(DRIFT_COLUMNS)}) "
                            f"VALUES ({', '.join('?' * (len(DRIFT_COLUMNS) + 2))})",
                            [run["file"], hold["hold"], *(figure[c] for c in DRIFT_COLUMNS)],
                        )
            db.execute("COMMIT")
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be written ({error})") from None
        finally:
            db.close()

    def moved(self, old: Path, new: Path) -> None:
        """``old`` set aside as ``new`` (``<run>.cut-N.h5``, ``<run>.earlier-N.h5``): its row
        follows it, not counted, with its holds (no replay); indexed afresh if it had none."""
        self.ensure()
        aside = set_aside_name(new)
        stat = new.stat()
        db = self._connect()
        try:
            db.execute("BEGIN IMMEDIATE")
            db.execute("DELETE FROM runs WHERE file = ?", (new.name,))
            changed = db.execute(
                "UPDATE runs SET file = ?, counted = 0, set_aside = ?, file_bytes = ?, "
                "file_mtime_ns = ? WHERE file = ?",
                (new.name, aside[1] if aside else "", stat.st_size, stat.st_mtime_ns, old.name),
            ).rowcount
            db.execute("COMMIT")
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be written ({error})") from None
        finally:
            db.close()
        if not changed or aside is None or aside[1] == "cut":
            # A cut file was indexed while it was written, or a recovered copy differs: afresh
            # (a cut file is never replayed: it has no holds to count).
            self.add([new])

    def forget(self, path: Path) -> None:
        self.ensure()
        db = self._connect()
        try:
            db.execute("DELETE FROM runs WHERE file = ?", (path.name,))
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be written ({error})") from None
        finally:
            db.close()

    def rebuild(self) -> list[str]:
        """Every row made again from the folder's recordings."""
        self.ensure()
        rows = [self._rows_of(p, None) for p in recordings_in(self.folder)]
        self._write(rows, replace_all=True)
        return [run["file"] for run, _ in rows]

    def sync(self) -> list[str]:
        """Index the recordings that are new or changed since they were indexed, forget the
        rows of files that are gone; the names indexed."""
        self.ensure()
        db = self._connect()
        try:
            known = {
                r["file"]: (r["file_bytes"], r["file_mtime_ns"])
                for r in db.execute("SELECT file, file_bytes, file_mtime_ns FROM runs")
            }
        finally:
            db.close()
        present = {p.name: p for p in recordings_in(self.folder)}
        changed = []
        for name, path in present.items():
            stat = path.stat()
            if known.get(name) != (stat.st_size, stat.st_mtime_ns):
                changed.append(path)
        gone = [name for name in known if name not in present]
        if gone:
            db = self._connect()
            try:
                db.executemany("DELETE FROM runs WHERE file = ?", [(g,) for g in gone])
            finally:
                db.close()
        return self.add(changed) if changed else []

    # -- questions ----------------------------------------------------------------------------

    def runs(self, query: Query | None = None) -> list[dict[str, Any]]:
        """The runs the query asks for, in the campaign's order, each with its ``holds`` (each
        hold with its ``cells``); ``rpm`` keeps only the holds at that speed."""
        query = query or Query()
        self.ensure()
        where: list[str] = []
        args: list[object] = []
        if query.dampers is not None:
            where.append("upper(dampers) = upper(?)")
            args.append(query.dampers)
        if query.theta_d_deg is not None:
            where.append("abs(theta_d_deg - ?) <= ?")
            args += [query.theta_d_deg, THETA_TOLERANCE_DEG]
        if query.counted_only:
            where.append("counted = 1")
        sql = "SELECT * FROM runs" + (f" WHERE {' AND '.join(where)}" if where else "")
        sql += " ORDER BY campaign, run_index IS NULL, run_index, set_aside, file"
        db = self._connect()
        try:
            runs = [dict(r) for r in db.execute(sql, args)]
            for run in runs:
                holds = [
                    dict(h)
                    for h in db.execute(
                        "SELECT * FROM holds WHERE file = ? ORDER BY hold", (run["file"],)
                    )
                ]
                for hold in holds:
                    del hold["file"]
                    hold["cells"] = [
                        {k: c[k] for k in CELL_COLUMNS}
                        for c in db.execute(
                            "SELECT * FROM hold_cells WHERE file = ? AND hold = ? ORDER BY rowid",
                            (run["file"], hold["hold"]),
                        )
                    ]
                    hold["drift"] = {
                        d["figure"]: {k: d[k] for k in DRIFT_COLUMNS[1:]}
                        for d in db.execute(
                            "SELECT * FROM hold_drift WHERE file = ? AND hold = ? ORDER BY rowid",
                            (run["file"], hold["hold"]),
                        )
                    }
                if query.rpm is not None:
                    tolerance = max(RPM_TOLERANCE * query.rpm, RPM_TOLERANCE_FLOOR)
                    holds = [h for h in holds if abs(h["speed_rpm"] - query.rpm) <= tolerance]
                run["holds"] = holds
        except sqlite3.Error as error:
            raise CatalogError(f"{self.path}: cannot be read ({error})") from None
        finally:
            db.close()
        if query.rpm is not None:
            runs = [r for r in runs if r["holds"]]
        return runs


def _fields(info: RecordingInfo) -> dict[str, Any]:
    return {name: getattr(info, name) for name in RecordingInfo.__dataclass_fields__}
