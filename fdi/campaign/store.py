"""Where a campaign's results live: one Parquet file per finished chunk, a manifest that
ties the folder to one spec, and the merged tables.

``DIR/campaign.json`` holds the spec's fingerprint; a folder holding another spec's
results is refused, so a resume never mixes two campaigns. ``DIR/chunks/runs-NNNNN.parquet``
(and ``detect-NNNNN.parquet``) are written atomically as chunks finish, so an interrupted
campaign keeps every finished chunk and a re-run skips them. ``runs.parquet`` and
``detectability.parquet`` merge the chunks, sorted by run and scenario.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import logging
import math
import re
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..core.errors import ConfigError
from ..io.atomic import atomic_write, write_json
from ..sim.metrics import Summary
from .spec import CampaignSpec, Vary

__all__ = ["Store", "detect_schema", "flatten", "run_schema"]

log = logging.getLogger("fdi")

_TYPES = {
    "bool": pa.bool_(),
    "int": pa.int64(),
    "float": pa.float64(),
    "str": pa.string(),
    "list[float]": pa.list_(pa.float64()),
    "list[str]": pa.list_(pa.string()),
}
# summary fields with no flat column (the diagnosis' changes, the declarations' report):
# one JSON text column each
_JSON = ("list[tuple[float, str]]", "dict[str, Any]")


def _type(f: dataclasses.Field) -> str:
    return str(f.type).replace(" | None", "")


def summary_columns(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary's ``to_dict()`` as table cells: the fields of no flat type as JSON text."""
    out = dict(summary)
    for f in dataclasses.fields(Summary):
        if _type(f) in _JSON and out.get(f.name) is not None:
            out[f.name] = json.dumps(out[f.name], sort_keys=True)
    return out


def _columns(v: Vary) -> list[tuple[str, pa.DataType]]:
    """The columns of a varied key: one float per component of a numeric value, else one
    JSON text column."""
    f64 = pa.float64()
    if v.a is not None:  # uniform, normal
        return (
            [(v.key, f64)] if v.a.ndim == 0 else [(f"{v.key}[{i}]", f64) for i in range(v.a.size)]
        )
    opts = v.options
    if all(_is_number(x) for x in opts):
        return [(v.key, f64)]
    vectors = all(isinstance(x, list) and x and all(_is_number(y) for y in x) for x in opts)
    if vectors and len({len(x) for x in opts}) == 1:
        return [(f"{v.key}[{i}]", f64) for i in range(len(opts[0]))]
    return [(v.key, pa.string())]


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def flatten(spec: CampaignSpec, values: dict[str, Any]) -> dict[str, Any]:
    """A run's varied values as table columns."""
    out: dict[str, Any] = {}
    for v in spec.vary:
        cols = _columns(v)
        x = values[v.key]
        if cols[0][1] == pa.string():
            out[v.key] = json.dumps(x, sort_keys=True)
        elif len(cols) == 1 and cols[0][0] == v.key:
            out[v.key] = float(x)
        else:
            out.update({name: float(y) for (name, _), y in zip(cols, x, strict=True)})
    return out


def run_schema(spec: CampaignSpec) -> pa.Schema:
    """One row per run and scenario: identity, the varied values, what the campaign derives
    (fault size, the truly faulty axes, isolation, accommodation benefit), every summary
    metric, and the error of a run that failed."""
    fields = [
        ("run", pa.int64()),
        ("scenario", pa.string()),
        ("chunk", pa.int64()),
        ("seed", pa.int64()),
        ("error", pa.string()),
    ]
    for v in spec.vary:
        fields += _columns(v)
    fields += [
        ("fault_size", pa.float64()),
        ("true_axes", pa.list_(pa.string())),
        ("isolation_correct", pa.bool_()),
        ("accommodation_benefit", pa.float64()),
    ]
    for f in dataclasses.fields(Summary):
        t = _type(f)
        fields.append((f.name, pa.string() if t in _JSON else _TYPES[t]))
    return pa.schema(fields)


def detect_schema(spec: CampaignSpec) -> pa.Schema:
    """One row per posture and direction of the detectability map."""
    fields = [("point", pa.int64()), ("q1", pa.float64()), ("q2", pa.float64())]
    fields += [("direction", pa.int64()), ("direction_vector", pa.list_(pa.float64()))]
    fields += [("minimum_detectable_bias", pa.float64()), ("error", pa.string())]
    return pa.schema(fields)


def _parquet_bytes(table: pa.Table) -> bytes:
    buffer = io.BytesIO()
    pq.write_table(table, buffer)
    return buffer.getvalue()


def _write_table(path: Path, table: pa.Table) -> bytes:
    data = _parquet_bytes(table)
    atomic_write(path, lambda f: f.write(data))
    return data


class Store:
    """The output folder of one campaign."""

    def __init__(self, out: Path, spec: CampaignSpec) -> None:
        self.out = Path(out)
        self.spec = spec
        self.chunks = self.out / "chunks"

    def open(self) -> None:
        """Create the folder, or check that it holds this spec's campaign."""
        manifest = self.out / "campaign.json"
        if manifest.exists():
            try:
                held = json.loads(manifest.read_text())
                fingerprint, inputs = held.get("fingerprint"), dict(held.get("inputs", {}))
            except (OSError, ValueError, AttributeError, TypeError):
                fingerprint, inputs = None, {}
            if fingerprint != self.spec.fingerprint:
                changed = [p for p, h in self.spec.inputs if inputs.get(p, h) != h]
                what = (
                    f"{changed[0]} changed since it started, and a resume would mix its "
                    "results with the new file's"
                    if changed
                    else "its spec, its base config or the fdi version differ from this one"
                )
                raise ConfigError(
                    f"--out {self.out}: holds the results of another campaign ({what}); give "
                    "another --out, or remove the folder to start again"
                )
        self.chunks.mkdir(parents=True, exist_ok=True)
        write_json(
            manifest,
            {
                "fingerprint": self.spec.fingerprint,
                "spec": self.spec.path,
                "base": self.spec.base_path,
                "runs": self.spec.runs,
                "chunks": self.spec.chunks,
                "scenarios": list(self.spec.scenarios),
                "inputs": dict(self.spec.inputs),
            },
        )

    def _path(self, kind: str, c: int) -> Path:
        return self.chunks / f"{kind}-{c:05d}.parquet"

    def _expected(self, kind: str, c: int) -> list[int]:
        """The run indices (or the grid point) chunk c of ``kind`` holds, row by row."""
        if kind == "runs":
            return [r for r in self.spec.chunk_runs(c) for _ in self.spec.scenarios]
        per = len(self.spec.detectability.directions) if self.spec.detectability else 0
        return [c] * per

    def done(self, kind: str) -> set[int]:
        """The chunks of ``kind`` ('runs' or 'detect') already written whole: each file's
        checksum and the rows it names (its sidecar) are verified, and a chunk that fails
        (truncated, another chunk's rows, edited) is removed, said in one line, and runs
        again."""
        pattern = re.compile(rf"{kind}-(\d{{5}})\.parquet")
        found = (pattern.fullmatch(p.name) for p in self.chunks.glob(f"{kind}-*.parquet"))
        out = set()
        for c in sorted(int(m.group(1)) for m in found if m):
            why = self._damage(kind, c)
            if why is None:
                out.add(c)
                continue
            log.warning("fdi-campaign: chunk %s-%05d %s; it runs again", kind, c, why)
            for path in (self._path(kind, c), self._sidecar(kind, c)):
                path.unlink(missing_ok=True)
        return out

    def _sidecar(self, kind: str, c: int) -> Path:
        return self.chunks / f"{kind}-{c:05d}.json"

    def _damage(self, kind: str, c: int) -> str | None:
        """What is wrong with chunk c's file, or None when it is whole and its own."""
        try:
            side = json.loads(self._sidecar(kind, c).read_text())
            data = self._path(kind, c).read_bytes()
        except (OSError, ValueError):
            return "has no record of its checksum (it was not written whole)"
        if not isinstance(side, dict) or side.get("sha256") != hashlib.sha256(data).hexdigest():
            return "does not match its checksum (truncated or edited)"
        key = "run" if kind == "runs" else "point"
        if side.get("chunk") != c or side.get(key) != self._expected(kind, c):
            return "holds rows of another chunk"
        return None

    def write_chunk(self, kind: str, c: int, rows: list[dict[str, Any]]) -> None:
        """Chunk c's rows, then its sidecar: the file's checksum and the rows it holds."""
        schema = run_schema(self.spec) if kind == "runs" else detect_schema(self.spec)
        table = pa.Table.from_pylist(rows, schema=schema)
        data = _write_table(self._path(kind, c), table)
        key = "run" if kind == "runs" else "point"
        side = {"chunk": c, key: [int(r[key]) for r in rows]}
        side["sha256"] = hashlib.sha256(data).hexdigest()
        write_json(self._sidecar(kind, c), side)

    def merge(self, kind: str, name: str) -> pa.Table | None:
        """Merge the chunks of ``kind`` into ``DIR/name`` (atomically); None if none."""
        paths = sorted(self.chunks.glob(f"{kind}-*.parquet"))
        if not paths:
            return None
        table = pa.concat_tables([pq.read_table(p) for p in paths])
        keys = [("run", "ascending")] if kind == "runs" else [("point", "ascending")]
        if kind == "runs":
            order = {s: i for i, s in enumerate(self.spec.scenarios)}
            rank = pa.array([order.get(s, math.inf) for s in table.column("scenario").to_pylist()])
            table = table.append_column("_rank", rank)
            keys.append(("_rank", "ascending"))
        else:
            keys.append(("direction", "ascending"))
        table = table.sort_by(keys)
        if "_rank" in table.column_names:
            table = table.drop_columns(["_rank"])
        _write_table(self.out / name, table)
        return table
