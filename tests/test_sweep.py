"""Sweeps: local processes and a Dask LocalCluster give the same runs (issue 6 item 7)."""
import csv

import pytest

from sphehd import ConfigError
from sphehd.sweep import parse_grid, run_sweep

GRID = {"U": ["2.5e-05", "5e-05"]}
FIXED = {"resolution": 10, "t_end": 0.05}


def _check(rows, out):
    assert len(rows) == 2
    assert all(r["status"] == "ok" for r in rows)
    with open(out / "summary.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["U"]) for r in table] == [2.5e-05, 5e-05]
    assert (out / "sweep.png").stat().st_size > 1000
    return {float(r["U"]): float(r["l2_error"]) for r in table}


def test_sweep_local_and_dask_agree(tmp_path):
    distributed = pytest.importorskip("distributed")
    rows, _ = run_sweep("couette", GRID, FIXED, tmp_path / "local", jobs=2)
    local = _check(rows, tmp_path / "local")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rows, _ = run_sweep("couette", GRID, FIXED, tmp_path / "dask", dask=cluster)
    remote = _check(rows, tmp_path / "dask")
    for u in local:
        assert remote[u] == pytest.approx(local[u], rel=1e-9)
    # the runs differ (the metric is not a constant)
    assert local[2.5e-05] != local[5e-05]


def test_sweep_bad_input():
    with pytest.raises(ConfigError, match="--grid"):
        parse_grid(["U"])
    with pytest.raises(ConfigError, match="resolution"):
        run_sweep("couette", {"resolution": ["-3"]}, {}, "/tmp/never-written")


def test_sweep_dask_unreachable(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(ConfigError, match="no Dask scheduler"):
        run_sweep("couette", GRID, FIXED, tmp_path, dask="tcp://127.0.0.1:9", dask_timeout=2)
