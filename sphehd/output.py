"""Files a run writes. Every file is written atomically: to a temporary file in the same
folder, flushed and fsynced, then moved into place with ``os.replace``, so a crash never
leaves a half-written file and the previous version survives until the new one is whole."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


class OutputError(OSError):
    pass


def atomic_write_bytes(path, data: bytes):
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name + ".", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from e


def _jsonable(o):
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def write_json(path, obj):
    atomic_write_bytes(path, (json.dumps(obj, indent=2, default=_jsonable) + "\n").encode())


def write_series_csv(path, series: dict):
    if not series:
        return
    keys = list(series)
    n = max(len(series[k]) for k in keys)
    lines = [",".join(keys)]
    for i in range(n):
        row = []
        for k in keys:
            v = series[k]
            row.append(repr(float(v[i])) if i < len(v) else "")
        lines.append(",".join(row))
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def read_series_csv(path):
    with open(path) as f:
        keys = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2)
    return {k: data[:, i] for i, k in enumerate(keys)}
