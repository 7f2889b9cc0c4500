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


def _umask() -> int:
    """The process's umask, read from /proc where Linux gives it (setting it to read it
    would change it for every thread for a moment)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes):
    """Write ``data`` to ``path`` through a temporary file in the same folder and a
    rename, so a reader never sees half a file; the file's mode follows the user's umask
    (as ``open`` would give it), not the 0600 of the temporary file."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name + ".", suffix=".tmp")
        try:
            os.fchmod(fd, 0o666 & ~_umask())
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


def atomic_savez(path, **arrays):
    """np.savez to a temporary file, then os.replace (the previous file stays readable
    until the new one is complete)."""
    import io
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def contour_arrays(contours: dict, prefix="c_") -> dict:
    """Interface lines by time (``{t: [(m, 2) arrays]}``) as npz arrays: key
    ``"<prefix><t>/<k>"`` for line k at time t, and ``"<prefix>times"``."""
    out = {f"{prefix}{float(t):g}/{k}": np.asarray(line, dtype=np.float64)
           for t, lines in contours.items() for k, line in enumerate(lines)}
    out[prefix + "times"] = np.array(sorted(float(t) for t in contours), dtype=np.float64)
    return out


def write_contours(path, contours: dict):
    """``contours.npz`` of ``bubble_breakup`` (:func:`contour_arrays` without a prefix),
    written atomically."""
    atomic_savez(path, **contour_arrays(contours, prefix=""))


def contours_from_arrays(z, prefix="") -> dict:
    """Inverse of :func:`write_contours` / :func:`contour_arrays` (``z`` an npz or dict)."""
    files = list(z.files if hasattr(z, "files") else z.keys())
    out = {}
    for t in np.asarray(z[prefix + "times"]).tolist():
        keys = [k for k in files if k.startswith(f"{prefix}{t:g}/")]
        keys.sort(key=lambda k: int(k.rsplit("/", 1)[1]))
        out[float(t)] = [np.asarray(z[k]) for k in keys]
    return out


def read_contours(path) -> dict:
    with np.load(path) as z:
        return contours_from_arrays(z)


# --- snapshots and ParaView files -----------------------------------------------------

def snapshot_arrays(model) -> dict:
    """Fluid-particle fields of a snapshot (ghosts excluded)."""
    p = model.particles
    out = {"x": p.x, "v": p.v, "p": p.p, "rho": p.rho, "vol": p.vol, "m": p.m,
           "phase": p.phase, "id": p.id}
    for k, a in p.fields.items():
        out[k] = a
    return out


def write_final_snapshot(path, sim, params: dict):
    """The particle arrays at the end of a run (``final.npz``, same layout as a snapshot;
    for a failed run, the last good state)."""
    m = sim.model
    atomic_savez(path, time=np.float64(m.time), step=np.int64(m.step_count),
                 params=np.array(json.dumps(params, default=_jsonable)), **snapshot_arrays(m))


def read_snapshot(path) -> dict:
    with np.load(path) as z:
        snap = {k: z[k] for k in z.files if k != "params"}
        snap["params"] = json.loads(str(z["params"])) if "params" in z.files else {}
    snap["time"] = float(snap["time"])
    snap["step"] = int(snap["step"])
    return snap


class SnapshotWriter:
    """Writes ``snapshots/snap_NNNNNN.npz`` (time, step, params and every particle array)
    and, with ``vtk=True``, ``vtk/snap_NNNNNN.vtu`` plus the ``run.pvd`` collection with
    the simulated times, via pyevtk (point data: every field; vectors as 3-component)."""

    def __init__(self, outdir, params: dict, vtk=True):
        self.outdir = Path(outdir)
        self.params_json = json.dumps(params, default=_jsonable)
        self.vtk = vtk
        self.entries = []          # (step, time, vtu relative path)
        pvd = self.outdir / "run.pvd"
        if vtk and pvd.exists():   # a resumed run appends to the collection
            import xml.etree.ElementTree as ET
            for d in ET.parse(pvd).getroot().iter("DataSet"):
                f = d.get("file")
                step = int(f.rsplit("_", 1)[1].split(".")[0])
                self.entries.append((step, float(d.get("timestep")), f))
        (self.outdir / "snapshots").mkdir(parents=True, exist_ok=True)
        if vtk:
            (self.outdir / "vtk").mkdir(parents=True, exist_ok=True)

    def __call__(self, sim):
        m = sim.model
        arrays = snapshot_arrays(m)
        name = f"snap_{m.step_count:07d}"
        atomic_savez(self.outdir / "snapshots" / f"{name}.npz", time=np.float64(m.time),
                     step=np.int64(m.step_count), params=np.array(self.params_json), **arrays)
        if self.vtk:
            self._write_vtu(name, arrays, m.time)
            self.entries = [e for e in self.entries if e[0] < m.step_count]
            self.entries.append((m.step_count, float(m.time), f"vtk/{name}.vtu"))
            self._write_pvd()

    def _write_vtu(self, name, arrays, t):
        from pyevtk.hl import pointsToVTK
        x = arrays["x"]
        n, dim = x.shape
        coords = [np.ascontiguousarray(x[:, d]) for d in range(dim)]
        while len(coords) < 3:
            coords.append(np.zeros(n))
        data = {}
        for k, a in arrays.items():
            if k == "x":
                continue
            a = np.asarray(a)
            if a.ndim == 1:
                data[k] = np.ascontiguousarray(a, dtype=np.float64)
            elif a.ndim == 2:
                comps = [np.ascontiguousarray(a[:, d], dtype=np.float64) for d in range(a.shape[1])]
                while len(comps) < 3:
                    comps.append(np.zeros(n))
                data[k] = tuple(comps[:3])
        tmp = self.outdir / "vtk" / f".{name}.tmp"
        pointsToVTK(str(tmp), *coords, data=data)
        os.replace(str(tmp) + ".vtu", self.outdir / "vtk" / f"{name}.vtu")

    def _write_pvd(self):
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for step, t, rel in self.entries:
            lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file="{rel}"/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_bytes(self.outdir / "run.pvd", "\n".join(lines).encode())


def load(run_dir):
    """Everything a notebook needs from a run folder: ``metrics`` (dict), ``series``
    (dict of arrays from series.csv), ``snapshots`` (list of dicts of arrays, in step
    order, with ``time`` and ``step``) and ``final`` (the particle arrays at the end of the
    run, or None)."""
    run_dir = Path(run_dir)
    out = {"metrics": None, "series": {}, "snapshots": []}
    if (run_dir / "metrics.json").exists():
        out["metrics"] = json.loads((run_dir / "metrics.json").read_text())
    if (run_dir / "series.csv").exists():
        out["series"] = read_series_csv(run_dir / "series.csv")
    for f in sorted((run_dir / "snapshots").glob("snap_*.npz")):
        snap = read_snapshot(f)
        snap.pop("params")
        out["snapshots"].append(snap)
    out["final"] = read_snapshot(run_dir / "final.npz") if (run_dir / "final.npz").exists() \
        else None
    return out


def read_vtu(path) -> dict:
    """Read back a .vtu written by pyevtk (raw appended data): ``{"points": (n, 3),
    name: array}``. Used by the tests to check what ParaView will be given."""
    import xml.etree.ElementTree as ET
    raw = Path(path).read_bytes()
    start = raw.index(b"<AppendedData")
    head = raw[:start] + b"</VTKFile>"
    root = ET.fromstring(head)
    byte_order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    hdr = {"UInt32": "u4", "UInt64": "u8"}[root.get("header_type", "UInt64")]
    data0 = raw.index(b"_", raw.index(b">", start)) + 1
    types = {"Float64": "f8", "Float32": "f4", "Int32": "i4", "Int64": "i8", "UInt8": "u1",
             "Int8": "i1", "UInt32": "u4", "UInt64": "u8"}
    out = {}
    piece = root.find(".//Piece")
    out["n_points"] = int(piece.get("NumberOfPoints"))
    for sec, prefix in ((piece.find("Points"), "points"), (piece.find("PointData"), "")):
        if sec is None:
            continue
        for da in sec.findall("DataArray"):
            off = data0 + int(da.get("offset"))
            nbytes = int(np.frombuffer(raw[off:off + int(hdr[1])], dtype=byte_order + hdr)[0])
            arr = np.frombuffer(raw[off + int(hdr[1]):off + int(hdr[1]) + nbytes],
                                dtype=byte_order + types[da.get("type")])
            ncomp = int(da.get("NumberOfComponents", "1"))
            if ncomp > 1:
                arr = arr.reshape(-1, ncomp)
            out[prefix or da.get("Name")] = arr
    return out
