"""A sweep's run files: one JSON record per run (the resolved scenario it ran, with its fingerprint, and its
summary), each written atomically, and read back only when it belongs to the run asked for (``--resume``, the
report)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from copulacov.sweeps.sweep_file import RunSpec, Sweep

__all__ = ["RUN_FORMAT", "make_record", "read_record", "read_valid_record", "write_atomic"]

RUN_FORMAT = 2  # 2: each run records the resolved scenario it ran and its SHA-256


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: Path, data: str | bytes) -> None:
    """Writes ``data`` into a temporary file beside ``path`` and moves it into place (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would hide the results from the user's group
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def make_record(sweep: Sweep, spec: RunSpec, summary: dict[str, Any]) -> dict[str, Any]:
    """The record of one finished run: what it ran and its summary."""
    return {
        "format": RUN_FORMAT,
        "sweep": sweep.name,
        "trial": spec.trial.id,
        "label": spec.trial.label,
        "run": spec.run,
        "overrides": spec.overrides,
        "perturbation": sweep.perturbation,
        "scenario_sha256": spec.fingerprint,
        "scenario": spec.scenario_toml,
        "summary": summary,
    }


def read_record(path: Path) -> dict[str, Any] | None:
    """A run file's record, or None if it cannot be read as one (never half-written: see write_atomic)."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or not isinstance(record.get("summary"), dict):
        return None
    return record


def read_valid_record(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec`` if its file exists, parses and ran the same resolved scenario."""
    record = read_record(out / spec.relpath)
    if (
        record is None
        or record.get("format") != RUN_FORMAT
        or record.get("trial") != spec.trial.id
        or record.get("run") != spec.run
        or record.get("scenario_sha256") != spec.fingerprint
        or "covered_fraction" not in record["summary"]
    ):
        return None
    return record
