"""The ParaView output read back by an independent reader (meshio) holds the run's fields.

A two-phase EHD run with temperature (``ehd_tc``) writes snapshots every 5 steps, as npz
and as VTK (``vtk/snap_*.vtu`` and the ``run.pvd`` collection). Each ``.vtu`` is read
with ``meshio.read`` and compared with the npz snapshot of the same step: the points, the
phase and every field, exactly (both are float64).
"""
import subprocess
import sys
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

SNAPSHOT_EVERY = 5


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("vtk") / "run"
    cmd = [sys.executable, "-m", "sphehd", "run", "ehd_tc", "--set", "resolution=32",
           "--set", "t_end=0.005", "--snapshot-every", str(SNAPSHOT_EVERY), "--out", str(out),
           "--quiet"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return out


def _pad(a, width=3):
    """(n, dim) -> (n, 3) with zeros, as VTK stores 2D points and vectors."""
    a = np.asarray(a, dtype=np.float64)
    return np.hstack([a, np.zeros((a.shape[0], width - a.shape[1]))])


def _snapshots(run_dir):
    snaps = sorted((run_dir / "snapshots").glob("snap_*.npz"))
    assert len(snaps) >= 3
    return snaps


def test_vtu_holds_points_phase_and_fields_of_the_npz_snapshot(run_dir):
    """For every snapshot after the first step, the .vtu read by meshio has one vertex
    cell per particle, the points (z = 0), phase, p, v, phi, E and T of the npz snapshot
    of the same step, bitwise, and every other particle array of the snapshot too."""
    checked = 0
    for f in _snapshots(run_dir):
        with np.load(f) as z:
            snap = {k: z[k] for k in z.files}
        if int(snap["step"]) == 0:
            continue           # phi and E are computed by the first step
        mesh = meshio.read(run_dir / "vtk" / f.name.replace(".npz", ".vtu"))
        n, dim = snap["x"].shape
        assert dim == 2
        assert np.array_equal(mesh.points, _pad(snap["x"]))
        assert [(c.type, len(c.data)) for c in mesh.cells] == [("vertex", n)]
        pd = mesh.point_data
        for k in ("phase", "p", "phi", "T"):
            assert k in pd, f"{f.name}: {k!r} missing from the VTK output"
            assert np.array_equal(pd[k].reshape(n), snap[k].astype(np.float64)), (f.name, k)
        for k in ("v", "E"):
            assert k in pd, f"{f.name}: {k!r} missing from the VTK output"
            assert np.array_equal(pd[k], _pad(snap[k])), (f.name, k)
        assert np.unique(pd["phase"]).tolist() == [0.0, 1.0]
        assert np.ptp(pd["T"]) > 0 and np.ptp(pd["phi"]) > 0 and np.abs(pd["E"]).max() > 0
        for k, a in snap.items():
            if k in ("time", "step", "params", "x"):
                continue
            assert k in pd, f"{f.name}: {k!r} missing from the VTK output"
            want = _pad(a) if a.ndim == 2 else a.astype(np.float64)
            assert np.array_equal(pd[k].reshape(want.shape), want), (f.name, k)
        checked += 1
    assert checked >= 2


def test_pvd_lists_every_vtu_with_its_snapshot_time(run_dir):
    """run.pvd (read with ElementTree) lists one dataset per snapshot, in step order,
    each pointing at an existing .vtu with the npz snapshot's simulated time."""
    sets = list(ET.parse(run_dir / "run.pvd").getroot().iter("DataSet"))
    snaps = _snapshots(run_dir)
    assert [d.get("file") for d in sets] == [f"vtk/{f.stem}.vtu" for f in snaps]
    for d, f in zip(sets, snaps):
        assert (run_dir / d.get("file")).exists()
        with np.load(f) as z:
            assert float(d.get("timestep")) == float(z["time"])
