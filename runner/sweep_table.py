"""A sweep's table: DIR/runs.jsonl (the log, a line appended as each run finishes; what resuming reads),
and DIR/runs.csv and DIR/runs.parquet written again from it (one row a run, the same columns in both).

Columns: run_id, the axes in the sweep file's order, status, reason, then every other key sorted. In the
CSV nested values (lists, tables) are JSON; in Parquet a column is typed by what its rows hold (bool,
int64, float64 or string; a column mixing kinds, or of nested values, is JSON text), a missing value null.
The plan-following statistics are columns of their own as well (flat_statistics: plan_tracking_p95_m and
the like), so a table filters and plots them without parsing JSON.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["append_row", "columns", "end_torn_line", "flat_statistics", "read_rows", "write_tables"]

FLAT_STATISTICS = {"plan_tracking_m": ("median", "p95", "max"), "course_error_deg": ("median", "p95")}
"""the result's tables (runner.metrics.summarise) whose figures a row also has as columns"""


def flat_statistics(result: dict[str, Any]) -> dict[str, Any]:
    """A result's FLAT_STATISTICS as columns: plan_tracking_m {"p95": 2.1} -> plan_tracking_p95_m 2.1 (null
    when the run has none: the baseline has no plan); nothing for a result without the key."""
    flat: dict[str, Any] = {}
    for key, statistics in FLAT_STATISTICS.items():
        if key not in result:
            continue
        name, unit = key.rsplit("_", 1)
        table = result[key] if isinstance(result[key], dict) else {}
        flat.update({f"{name}_{statistic}_{unit}": table.get(statistic) for statistic in statistics})
    return flat


def read_rows(store: Path) -> list[dict[str, Any]]:
    """The rows a sweep has written (a torn last line, from an interrupted write, is dropped)."""
    if not store.exists():
        return []
    rows = []
    for line in store.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("run_id"), str):
            rows.append(row)
    return rows


def end_torn_line(store: Path) -> None:
    """A log whose last line was cut short (an interrupted write) gets its newline, so that the next row
    starts a line of its own instead of being glued to the torn one and lost with it."""
    if not store.exists() or store.stat().st_size == 0:
        return
    with store.open("rb+") as handle:
        handle.seek(-1, 2)
        if handle.read(1) != b"\n":
            handle.write(b"\n")


def append_row(store: Path, row: dict[str, Any]) -> None:
    with store.open("a", encoding="utf-8") as handle:
        handle.write(json.dumps(row, sort_keys=True) + "\n")


def columns(rows: Sequence[dict[str, Any]], axes: Sequence[str]) -> list[str]:
    first = ["run_id", *axes, "status", "reason"]
    return first + sorted({key for row in rows for key in row} - set(first))


def write_tables(out: Path, rows: Iterable[dict[str, Any]], axes: Sequence[str]) -> None:
    """out/runs.csv and out/runs.parquet, each replaced whole (a reader never sees half a file)."""
    rows = list(rows)
    names = columns(rows, axes)
    _write_csv(out / "runs.csv", rows, names)
    _write_parquet(out / "runs.parquet", rows, names)


def _write_csv(path: Path, rows: list[dict[str, Any]], names: list[str]) -> None:
    temporary = path.with_suffix(".csv.tmp")
    with temporary.open("w", encoding="utf-8", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for row in rows:
            writer.writerow({key: _json_if_nested(value) for key, value in row.items()})
    temporary.replace(path)


def _write_parquet(path: Path, rows: list[dict[str, Any]], names: list[str]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays, fields = [], []
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _kind(values)
        if kind == "json":
            values = [None if value is None else json.dumps(value) for value in values]
        elif kind == "float64":
            values = [None if value is None else float(value) for value in values]
        arrow_type = {"bool": pa.bool_(), "int64": pa.int64(), "float64": pa.float64()}.get(kind, pa.string())
        arrays.append(pa.array(values, type=arrow_type))
        fields.append(pa.field(name, arrow_type))
    temporary = path.with_suffix(".parquet.tmp")
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), temporary)
    temporary.replace(path)


def _kind(values: list[Any]) -> str:
    """One Parquet type for a column: that of every value there, or JSON text when they differ."""
    kinds = {_value_kind(value) for value in values if value is not None}
    if kinds == {"int64", "float64"}:
        return "float64"
    return kinds.pop() if len(kinds) == 1 else ("json" if kinds else "string")


def _value_kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int64" if -(2**63) <= value < 2**63 else "json"
    if isinstance(value, float):
        return "float64"
    if isinstance(value, str):
        return "string"
    return "json"


def _json_if_nested(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, (dict, list)) else value
