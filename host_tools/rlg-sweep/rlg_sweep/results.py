"""The results table: rows keyed by the point's hash, in a Parquet file with a
CSV beside it. Both are rewritten whole after every finished row
(host_tools/python/output_file.py: a temporary file in the same folder,
flushed to disk and renamed over the old one), with SIGINT and SIGTERM held
off for the moment of the write: a reader (or a resumed sweep) sees the old
table or the new one, never a part of one, and a row that has finished is on
disk before the next one is awaited.
"""
from __future__ import annotations

import json
from pathlib import Path

import interrupt
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
from output_file import write_whole

# Columns that say where and how fast a row was made, not what it measured.
PROVENANCE = ("wall_s", "cpu_s", "run_host", "run_worker")


class Results:
    """Rows by key; load() reads an existing table (to resume)."""

    def __init__(self, folder):
        self.folder = Path(folder)
        self.parquet = self.folder / "results.parquet"
        self.csv = self.folder / "results.csv"
        self.rows: dict[str, dict] = {}
        self.on_disk = 0  # rows in the table as last written (or read)

    def load(self):
        if self.parquet.exists():
            try:
                table = pq.read_table(self.parquet)
            except Exception as e:  # pyarrow raises several kinds for a damaged file
                raise RuntimeError(f"{self.parquet}: cannot read the results to resume from: {e}") from None
            for row in table.to_pylist():
                self.rows[row["key"]] = row
        self.on_disk = len(self.rows)
        return self

    def __contains__(self, key):
        return key in self.rows

    def add(self, row: dict):
        self.rows[row["key"]] = row
        self.write()

    def table(self) -> pa.Table:
        rows = list(self.rows.values())
        cols: list[str] = []
        for r in rows:
            for k in r:
                if k not in cols:
                    cols.append(k)
        # Column types from the values; a column that is null everywhere stays a null column.
        data = {c: [r.get(c) for r in rows] for c in cols}
        return pa.table(data)

    def write(self):
        table = self.table()
        self.folder.mkdir(parents=True, exist_ok=True)
        with interrupt.held():
            write_whole(self.parquet, lambda p: pq.write_table(table, p), "rlg-sweep")
            # CSV: the nested-free copy for spreadsheets; the point column is JSON text already.
            write_whole(self.csv, lambda p: pacsv.write_csv(table, p), "rlg-sweep")
        self.on_disk = len(self.rows)


def comparable(row: dict) -> dict:
    """A row without its provenance columns (for comparing two runs)."""
    return {k: v for k, v in row.items() if k not in PROVENANCE}


def point_json(point: dict) -> str:
    return json.dumps(point, sort_keys=True, separators=(",", ":"))
