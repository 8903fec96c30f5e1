"""A sweep's folder: what it is, what is done, and the gathered table.

    DIR/sweep.json        the specification and the resolved scenario's SHA-256
    DIR/scenario.toml     the resolved base scenario
    DIR/chunks/*.parquet  one file per finished chunk, each written atomically
    DIR/samples.parquet   the gathered table (see `smcarm.study.runner` for its columns)
    DIR/sweep.log         JSON lines: when, where and how long each chunk ran

The table holds nothing of how it was computed (no times, hosts or workers), so it
depends on the scenario, the specification and the seed alone: the same bytes from one
worker or many, in one go or killed and resumed.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path

from smcarm._io import atomic_target, atomic_text
from smcarm.scenario.schema import ScenarioError

FORMAT = 1
_METRIC = re.compile(r"^(.*)_(\d+)(@.+)?$")


class StoreError(ScenarioError):
    """A folder that holds another sweep, or cannot be resumed; one line."""


def scenario_hash(resolved: dict, files: dict | None = None) -> str:
    """SHA-256 of a resolved scenario and of the files it reads (`Scenario.files`)."""
    parts = [resolved, files] if files else resolved
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


class Store:
    def __init__(self, root, manifest: dict):
        self.root = Path(root)
        self.manifest = manifest
        self.chunks = self.root / "chunks"

    @classmethod
    def open(cls, root, manifest: dict, scenario_toml: str, *, resume: bool) -> "Store":
        """Check ``root`` against ``manifest`` before anything runs; create it if new.

        A folder with a sweep needs ``resume``, and then the same specification and
        scenario; anything else is refused with what differs."""
        root = Path(root)
        path = root / "sweep.json"
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError):
                raise StoreError(f"{path} is not a sweep manifest; choose another --out") from None
            if not resume:
                raise StoreError(f"{root} already holds a sweep; pass --resume to continue it, "
                                 f"or choose another --out")
            differ = [k for k in sorted(set(old) | set(manifest)) if old.get(k) != manifest.get(k)]
            if differ:
                detail = "; ".join(_difference(k, old.get(k), manifest.get(k)) for k in differ)
                raise StoreError(f"cannot resume {root}: it holds a different sweep ({detail}); "
                                 f"use the same scenario, --set, --vary, --samples, --seed and "
                                 f"--controller, or another --out")
        else:
            root.mkdir(parents=True, exist_ok=True)
            atomic_text(root / "scenario.toml", scenario_toml)
            atomic_text(path, json.dumps(manifest, indent=1, sort_keys=True))
        return cls(root, manifest)

    # -- chunks -------------------------------------------------------------------------------

    def done(self) -> set[tuple[int, str]]:
        """(sample, controller) pairs already in chunk files."""
        import pyarrow.parquet as pq

        out = set()
        for file in sorted(self.chunks.glob("*.parquet")):
            t = pq.read_table(file, columns=["sample", "controller"])
            out.update(zip(t.column("sample").to_pylist(), t.column("controller").to_pylist()))
        return out

    def write_chunk(self, index: int, first: int, rows: list[dict]) -> Path:
        import pandas as pd

        path = self.chunks / f"c{index:02d}-s{first:08d}-n{len(rows)}.parquet"
        frame = pd.DataFrame(rows)
        with atomic_target(path) as tmp:
            frame.to_parquet(tmp, index=False, engine="pyarrow")
        return path

    def log(self, **entry) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / "sweep.log", "a") as f:
            f.write(json.dumps({"time": time.strftime("%Y-%m-%dT%H:%M:%S"), **entry}) + "\n")

    # -- the table ----------------------------------------------------------------------------

    def gather(self, paths: list[str]):
        """All chunk rows, one per (sample, controller), sorted by both, columns in a fixed
        order; written to ``samples.parquet`` atomically and returned."""
        import pandas as pd

        files = sorted(self.chunks.glob("*.parquet"))
        frames = [pd.read_parquet(f, engine="pyarrow") for f in files]
        if frames:
            table = pd.concat(frames, ignore_index=True)
        else:
            table = pd.DataFrame(columns=["sample", "controller", *paths, "status", "message"])
        table = table.sort_values(["sample", "controller"], kind="stable", ignore_index=True)
        if table.duplicated(["sample", "controller"]).any():
            raise StoreError(f"{self.chunks} holds a sample twice; remove the folder and rerun")
        head = ["sample", "controller", *paths, "status", "message"]
        metrics = sorted((c for c in table.columns if c not in head), key=metric_order)
        table = table[head + metrics]
        with atomic_target(self.root / "samples.parquet") as tmp:
            table.to_parquet(tmp, index=False, engine="pyarrow")
        return table


def metric_order(column: str):
    """Dense metrics first, then each grid; by metric name, then joint number."""
    m = _METRIC.match(column)
    if not m:
        return ("~", column, 0)
    return (m.group(3) or "", m.group(1), int(m.group(2)))


def metric_columns(table) -> list[str]:
    """The metric columns of a gathered table (everything after ``message``)."""
    cols = list(table.columns)
    return cols[cols.index("message") + 1:]


def _difference(key, old, new) -> str:
    if isinstance(old, dict) and isinstance(new, dict):
        keys = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
        return ", ".join(f"{key}.{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in keys)
    if key == "scenario_sha256":
        return "the resolved scenario differs"
    return f"{key}: {old!r} there, {new!r} now"
