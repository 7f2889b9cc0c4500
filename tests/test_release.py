"""What a new user meets first: outputs ParaView opens by default, a finished run that
resumes, file modes that follow the umask, the version, named errors of the plot and
thread options, and the reference series found from the installed package."""
import json
import os
import stat
import subprocess
import sys

import pytest

from sphehd.cli import main


def cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "sphehd", *args], capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.fixture
def laplace_run(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "laplace", "--set", "resolution=24", "--set", "t_end=0.02",
                 "--out", str(out), "--quiet"]) == 0
    return out


def test_a_plain_run_writes_vtk_snapshots_and_a_final_checkpoint(laplace_run):
    """Without snapshot options a run writes 50 snapshots over its end time (at most one a
    step) plus the final state, each as .vtu in run.pvd, and a checkpoint at its end."""
    pvd = (laplace_run / "run.pvd").read_text()
    vtus = sorted((laplace_run / "vtk").glob("*.vtu"))
    final_step = json.loads((laplace_run / "metrics.json").read_text())["steps"]
    assert len(vtus) >= min(final_step, 50) and pvd.count("<DataSet") == len(vtus)
    assert f"snap_{final_step:07d}.vtu" in pvd
    assert (laplace_run / "checkpoint.npz").is_file()


def test_snapshot_dt_0_writes_only_the_final_state(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "hydrostatic", "--set", "resolution=12", "--set", "t_end=0.05",
                 "--snapshot-dt", "0", "--out", str(out), "--quiet"]) == 0
    steps = json.loads((out / "metrics.json").read_text())["steps"]
    assert [f.name for f in (out / "vtk").glob("*.vtu")] == [f"snap_{steps:07d}.vtu"]
    assert (out / "run.pvd").read_text().count("<DataSet") == 1


def test_a_finished_run_resumes_to_a_later_end_time(laplace_run):
    steps = json.loads((laplace_run / "metrics.json").read_text())["steps"]
    assert main(["resume", str(laplace_run), "--t-end", "0.03", "--quiet"]) == 0
    m = json.loads((laplace_run / "metrics.json").read_text())
    assert m["status"] == "ok" and m["sim_time"] == pytest.approx(0.03)
    assert m["steps"] > steps


def test_output_modes_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "run"
        assert main(["run", "hydrostatic", "--set", "resolution=12", "--set", "t_end=0.05",
                     "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(old)
    for name in ("metrics.json", "series.csv", "final.npz", "run.pvd", "checkpoint.npz"):
        mode = stat.S_IMODE((out / name).stat().st_mode)
        assert mode == 0o644, (name, oct(mode))
    for f in (out / "vtk").glob("*.vtu"):
        assert stat.S_IMODE(f.stat().st_mode) & 0o044 == 0o044, f


def test_version_and_named_errors():
    from sphehd import __version__
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"sphehd {__version__}"
    r = cli("run", "hydrostatic", "--threads", "0", "--set", "resolution=12")
    assert r.returncode == 2 and "--threads 0" in r.stderr


def test_plot_animate_without_snapshots_is_a_named_error(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "hydrostatic", "--set", "resolution=12", "--set", "t_end=0.05",
                 "--snapshot-dt", "0", "--out", str(out), "--quiet"]) == 0
    for snap in (out / "snapshots").glob("*.npz"):
        snap.unlink()          # only the final state's snapshot is written; remove it
    r = cli("plot", str(out), "--animate")
    assert r.returncode == 2 and "no snapshots" in r.stderr and "Traceback" not in r.stderr


def test_sweep_workers_take_the_users_thread_setting(monkeypatch):
    from sphehd.sweep import worker_threads
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    assert worker_threads(1) == max(1, os.cpu_count() or 1)
    assert worker_threads(4, threads=3) == 3
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    assert worker_threads(1) == 1


def test_params_lists_the_numerical_parameters_and_the_cases_settings():
    r = cli("run", "laplace", "--params")
    assert r.returncode == 0
    assert "# numerical parameters (every case)" in r.stdout
    assert "h_over_dx" in r.stdout and "cfl" in r.stdout


def test_reference_series_ship_with_the_package():
    """The Basilisk series load from the installed package, not from a path beside the
    repository."""
    from sphehd import data
    names = data.names()
    assert {"hysing_tc1_basilisk_h128", "tc_migration_box4a_basilisk_ah64"} <= set(names)
    assert all(f"ehd_drop_sd{k}_basilisk_64cells" in names for k in range(1, 6))
    t, d = data.load("ehd_drop_sd1_basilisk_64cells").T
    assert t[-1] == pytest.approx(300.0, rel=0.02) and 0.05 < d[-1] < 0.08
    assert data.columns("hysing_tc1_basilisk_h128")[:2] == ["t", "centroid_y"]
    assert data.DIR.is_relative_to(os.path.dirname(__import__("sphehd").__file__))
    with pytest.raises(FileNotFoundError, match="shipped"):
        data.path("nope")
