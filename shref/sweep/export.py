"""Export a sweep database's ``results`` view to Parquet or CSV (chosen by the suffix).

The columns are :data:`~shref.sweep.database.RESULT_COLUMNS`: one row per (map, content
hash, scene, model, treatment, order, reference, settings) of the current tasks, with
every metric (short names of :data:`shref.measure.names.METRICS`, plus the whole metric
dict as JSON in ``metrics_json``), the noise floor, timings (seconds) and versions.
Parquet is written with pyarrow in row groups of :data:`BATCH` rows, so memory stays
bounded for any library; both formats are written to a temporary file and renamed.
"""

from __future__ import annotations

import csv
from os import PathLike
from pathlib import Path

from .._atomic import atomic_path
from ..errors import ShrefInputError
from .database import RESULT_COLUMNS, SweepDatabase

__all__ = ["export_results", "EXPORT_FORMATS", "BATCH"]

EXPORT_FORMATS = (".parquet", ".csv")

#: rows per Parquet row group (and per fetch from the database)
BATCH = 50_000

_INTEGER = {"order", "floats", "vertex_floats", "below_noise_floor", "drjit_threads", "run_id"}
_TEXT = {"map", "map_hash", "scene", "model", "treatment", "reference", "settings_key",
         "prediction", "label", "family", "window", "decision_reference", "shref_version",
         "mitsuba_version",
         "drjit_version", "numpy_version", "python_version", "variant", "host", "worker",
         "finished_utc", "task_key", "settings_json", "metrics_json"}


def _batches(db: SweepDatabase):
    batch = []
    for row in db.results():
        batch.append(row)
        if len(batch) == BATCH:
            yield batch
            batch = []
    if batch:
        yield batch


def _arrow_schema():
    import pyarrow as pa

    def kind(c):
        return pa.int64() if c in _INTEGER else pa.string() if c in _TEXT else pa.float64()

    return pa.schema([(c, kind(c)) for c in RESULT_COLUMNS])


def export_results(location: str | PathLike, target: str | PathLike) -> int:
    """Write the results of the sweep at ``location`` to ``target`` (``.parquet`` or
    ``.csv``); returns the number of rows written."""
    target = Path(target)
    suffix = target.suffix.lower()
    if suffix not in EXPORT_FORMATS:
        raise ShrefInputError(f"export format must be one of {', '.join(EXPORT_FORMATS)} (by "
                              "the file suffix)", target)
    n = 0
    with SweepDatabase(location, readonly=True) as db, atomic_path(target) as tmp:
        if suffix == ".csv":
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                writer = csv.DictWriter(fh, fieldnames=RESULT_COLUMNS)
                writer.writeheader()
                for batch in _batches(db):
                    writer.writerows(batch)
                    n += len(batch)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            schema = _arrow_schema()
            with pq.ParquetWriter(tmp, schema) as writer:
                for batch in _batches(db):
                    writer.write_table(pa.Table.from_pylist(batch, schema=schema))
                    n += len(batch)
    return n
