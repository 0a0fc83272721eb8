"""Provenance and plain-text/JSON output helpers shared by every command."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import platform
import sys

from reconstruct import __version__


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 16), b""):
            h.update(chunk)
    return h.hexdigest()


def provenance(inputs: dict | list | None = None, *, seed=None, settings: dict | None = None,
               command: list[str] | None = None) -> dict:
    """Project version, command line, SHA-256 of every input file, seed, model settings, time."""
    files = {}
    for p in (inputs or []):
        try:
            files[str(p)] = sha256_file(p)
        except OSError:
            files[str(p)] = None
    return {
        "project": "reconstruct",
        "version": __version__,
        "command": " ".join(command if command is not None else sys.argv),
        "inputs_sha256": files,
        "seed": seed,
        "settings": settings or {},
        "python": platform.python_version(),
        "time_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _clean(obj):
    """JSON-safe: NaN/inf -> None, numpy scalars -> float."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            obj = obj.item()
        except (ValueError, AttributeError):
            obj = obj.tolist()
            return _clean(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj) -> str:
    """JSON indented two spaces per level as json.dumps(indent=2) writes it, except that a list or object holding no
    list or object goes on one line: the same document, a trajectory point per line, and written by the C encoder
    (indent=2 falls back to the pure-Python one: 0.48 s for a 6-DOF path of 19 000 points, now 0.1 s)."""
    return _pretty(_clean(obj), "")


def _pretty(v, pad: str) -> str:
    items = v.values() if isinstance(v, dict) else v if isinstance(v, list) else ()
    if not any(isinstance(x, (dict, list)) for x in items):    # a scalar, or flat: one line
        return json.dumps(v, allow_nan=False)
    inner = pad + "  "
    if isinstance(v, dict):
        body = ",\n".join(f"{inner}{json.dumps(k)}: {_pretty(x, inner)}" for k, x in v.items())
        return "{\n" + body + "\n" + pad + "}"
    return "[\n" + ",\n".join(inner + _pretty(x, inner) for x in v) + "\n" + pad + "]"
