import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import sphehd
from sphehd.checkpoint import checkpoint_path
from sphehd.output import atomic_write_bytes, read_vtu
from sphehd.runner import resume_run, run_case

CASE = ("taylor_green", {"resolution": 24, "t_end": 0.2})


RESTART_CASES = [CASE, ("ehd_drop", {"resolution": 32, "t_end": 4.0, "steady_stop": False}),
                 ("tc_migration", {"resolution": 24, "t_end": 0.002}),
                 # 3D, on an octant of the box (three symmetry planes)
                 ("laplace", {"dim": 3, "symmetry": "octant", "resolution": 24,
                              "t_end": 0.1}),
                 # a gradual re-lay of the interface band running across the checkpoint
                 ("ehd_drop", {"resolution": 32, "t_end": 4.0, "steady_stop": False,
                               "relay_every": 0.3, "relay_steps": 10})]


@pytest.mark.parametrize("case", RESTART_CASES, ids=[c[0] for c in RESTART_CASES])
def test_restart_is_bitwise_identical(tmp_path, monkeypatch, case):
    """A run that crashes after step 7 (last checkpoint at step 5) and is resumed ends with
    bitwise the same particle arrays as the uninterrupted run (default threads and solver
    settings, AMG hierarchies of the PPE and of the potential solve reused across the
    restart, the temperature carried)."""
    from sphehd.simulation import Simulation
    CASE = case
    full = run_case(CASE[0], CASE[1], out=tmp_path / "full", quiet=True)["_sim"]
    done = Simulation.done

    def crashing(self):
        if self.model.step_count == 7:
            raise RuntimeError("simulated crash")
        return done(self)
    monkeypatch.setattr(Simulation, "done", crashing)
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_case(CASE[0], CASE[1], out=tmp_path / "part", quiet=True, checkpoint_every=5)
    monkeypatch.setattr(Simulation, "done", done)
    resumed = resume_run(tmp_path / "part", quiet=True)["_sim"]
    a, b = full.model.particles, resumed.model.particles
    assert full.model.step_count == resumed.model.step_count > 7
    for name in ("x", "v", "p", "rho", "vol", "id"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in a.fields:
        assert np.array_equal(a.fields[name], b.fields[name]), name
    assert full.series == resumed.series


def test_atomic_write_keeps_previous_file_on_crash(tmp_path, monkeypatch):
    target = tmp_path / "checkpoint.npz"
    atomic_write_bytes(target, b"old complete checkpoint")

    def boom(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match=str(target)):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old complete checkpoint"
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.npz"]    # no temp left


def test_snapshots_vtk_and_load(tmp_path):
    out = tmp_path / "snap"
    run_case("hydrostatic", {"resolution": 10, "t_end": 0.2}, out=out, quiet=True,
             snapshot_dt=0.1)
    run = sphehd.load(out)
    assert run["metrics"]["status"] == "ok"
    times = [s["time"] for s in run["snapshots"]]
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.2)
    assert run["snapshots"][-1]["x"].shape == (100, 2)
    # the .pvd lists every .vtu with its time; each .vtu parses and has the fields
    pvd = ET.parse(out / "run.pvd").getroot()
    files = [(float(d.get("timestep")), d.get("file")) for d in pvd.iter("DataSet")]
    assert [t for t, _ in files] == times
    vtu = read_vtu(out / files[-1][1])
    last = run["snapshots"][-1]
    assert vtu["n_points"] == 100
    assert {"v", "p", "phase", "id", "rho"} <= set(vtu)
    np.testing.assert_array_equal(vtu["points"][:, :2], last["x"])
    np.testing.assert_array_equal(vtu["p"], last["p"])
    np.testing.assert_array_equal(vtu["v"][:, :2], last["v"])


def test_overwrite_removes_the_earlier_runs_outputs_only(tmp_path):
    """A re-run with overwrite must not leave the earlier run's snapshots (``load`` reads
    every snap_*.npz, so a shorter re-run would mix with the longer first one),
    and files the user put in the folder stay."""
    out = tmp_path / "run"
    run_case("hydrostatic", {"resolution": 10, "t_end": 0.3}, out=out, quiet=True,
             snapshot_dt=0.1)
    (out / "notes.txt").write_text("mine")
    assert len(sphehd.load(out)["snapshots"]) == 4
    run_case("hydrostatic", {"resolution": 10, "t_end": 0.1}, out=out, quiet=True,
             overwrite=True, snapshot_dt=0.1)
    run = sphehd.load(out)
    assert [s["time"] for s in run["snapshots"]] == [0.0, pytest.approx(0.1)]
    assert len(list((out / "vtk").glob("*.vtu"))) == 2
    assert (out / "notes.txt").read_text() == "mine"


def test_a_series_that_appears_after_a_resume_is_padded():
    """A run resumed from a checkpoint written before its case recorded a series (e.g.
    ehd_drop's D_interface) keeps every series aligned with t: the new one starts
    with NaN, and ehd_drop's measure averages its finite part."""
    from sphehd.cases import hydrostatic
    from sphehd.params import resolve
    sim = hydrostatic.build(resolve(hydrostatic.Params, {"resolution": 10}))
    sim.series = {"t": [0.0, 1.0], "a": [5.0, 6.0]}
    sim.record(t=2.0, a=7.0, new=3.0)
    assert sim.series["t"] == [0.0, 1.0, 2.0]
    assert np.isnan(sim.series["new"][:2]).all() and sim.series["new"][2] == 3.0
    from sphehd.diagnostics import finite_mean
    assert finite_mean(np.array(sim.series["new"])) == 3.0


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_ctrl_c_writes_checkpoint_and_resume_finishes(tmp_path, sig):
    """Ctrl-C and SIGTERM (kill, a scheduler's time limit) end the run after the step
    under way, with metrics.json saying so and a checkpoint that resumes."""
    out = tmp_path / "int"
    proc = subprocess.Popen([sys.executable, "-m", "sphehd", "run", "couette", "--set",
                             "resolution=24", "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # wait until stepping has started (params.json is written before building)
    deadline = time.time() + 300
    while not (out / "params.json").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(4.0)
    proc.send_signal(getattr(signal, sig))
    proc.communicate(timeout=300)
    if proc.returncode == 0:
        pytest.skip("run finished before the interrupt arrived")
    assert proc.returncode == 130
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed" and "interrupted" in m["reason"] and sig in m["reason"]
    assert checkpoint_path(out).exists()
    res = resume_run(out, quiet=True)
    assert res["status"] == "ok" and res["sim_time"] == pytest.approx(1.0)


def test_failed_run_keeps_last_good_state(tmp_path):
    """A run that goes wrong (here: a lid so fast that particles cross the walls) stops
    with status "failed", a reason saying what, where and when, and a checkpoint of the
    last good state."""
    out = tmp_path / "bad"
    r = run_case("lid_cavity", {"resolution": 12, "U": 1e4, "t_end": 1.0, "cfl": 1.0},
                 out=out, quiet=True)
    assert r["status"] == "failed"
    assert "step" in r["reason"] and "t =" in r["reason"] and "last good state" in r["reason"]
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed"
    with np.load(checkpoint_path(out)) as z:
        x = z["p_x"]
    assert np.all(np.isfinite(x)) and x.min() >= 0.0 and x.max() <= 1.0


def test_time_step_collapse_stops_the_run():
    from sphehd.cases import couette
    from sphehd.errors import SimulationError
    from sphehd.params import resolve
    sim = couette.build(resolve(couette.Params, {"resolution": 8, "t_end": 1.0}))
    sim.max_steps = 3
    sim.run()
    sim.max_steps = None
    sim.model.particles.v[0, 0] = 1e9        # a blow-up: the CFL bound collapses
    with pytest.raises(SimulationError, match="time step collapsed"):
        sim.run()


def test_speed_blowup_stops_the_run_and_keeps_the_state_before_it(tmp_path, monkeypatch):
    """A step whose max |v| jumps 1000x is undone: metrics.json says failed with the
    reason, and the checkpoint holds the particles of the step before."""
    from sphehd.model import Model
    step = Model.step
    snap = {}

    def bad_step(self, dt=None, limiter=None):
        if self.step_count == 25:
            snap["x"] = self.particles.x.copy()
            snap["t"] = self.time
            info = step(self, dt, limiter)
            self.particles.v *= 1000.0
            info.max_speed *= 1000.0
            return info
        return step(self, dt, limiter)
    monkeypatch.setattr(Model, "step", bad_step)
    res = run_case("taylor_green", {"resolution": 16, "t_end": 1.0}, out=tmp_path / "r",
                   quiet=True)
    assert res["status"] == "failed" and "blow-up" in res["reason"]
    z = np.load(tmp_path / "r" / "checkpoint.npz")
    assert np.array_equal(z["p_x"], snap["x"])
    assert float(z["m_time"]) == snap["t"]


def test_run_lands_on_stop_time_with_equal_last_steps():
    """The last steps before stop_time are equal (no short last step; the pressure of a
    projection step depends on dt) and the steps before them are the stable dt."""
    from types import SimpleNamespace

    from sphehd.simulation import LANDING_STEPS, Simulation
    sim = Simulation.__new__(Simulation)
    sim.stop_time = 1.0
    sim.model = SimpleNamespace(time=0.0)
    dt_stable = 1.0 / 37.3
    steps = []
    while sim.model.time < sim.stop_time - 1e-12:
        dt, limiter = sim._landing_dt(dt_stable, "cfl")
        steps.append(dt)
        sim.model.time += dt
    assert abs(sim.model.time - 1.0) < 1e-12
    assert steps[: -LANDING_STEPS] == [dt_stable] * (len(steps) - LANDING_STEPS)
    last = np.array(steps[-LANDING_STEPS:])
    assert np.ptp(last) < 1e-12 and last[0] > (1 - 1.0 / LANDING_STEPS) * dt_stable


def test_resumed_run_keeps_the_contours_recorded_before_the_checkpoint(tmp_path):
    """bubble_breakup records interface lines at t* = 3.2, 3.6, ...: those recorded before a
    checkpoint are in it, so the resumed run's contours.npz has every time."""
    from sphehd.output import read_contours
    rd = tmp_path / "bb"
    run_case("bubble_breakup", {"resolution": 24, "t_end_star": 3.4}, out=rd, quiet=True,
             checkpoint_every=5)
    first = read_contours(rd / "contours.npz")
    assert sorted(first) == [3.2]
    resume_run(rd, t_end=3.7 * np.sqrt(2.0), quiet=True)
    both = read_contours(rd / "contours.npz")
    assert sorted(both) == [3.2, 3.6]
    for a, b in zip(first[3.2], both[3.2]):
        assert np.array_equal(a, b)


def test_non_finite_velocity_stops_the_run_with_where_and_when(tmp_path, monkeypatch):
    """Issue 8 guard: a NaN in the velocity (here injected after step 5) stops the run
    with a named error saying what, at which step and time, before any particle moves;
    metrics.json records the failure and the checkpoint holds finite particles."""
    from sphehd.model import Model
    step = Model.step

    def poisoned(self, dt=None, limiter=None):
        if self.step_count == 5:
            self.particles.v[7, 1] = np.nan
        return step(self, dt, limiter)
    monkeypatch.setattr(Model, "step", poisoned)
    res = run_case("taylor_green", {"resolution": 16, "t_end": 1.0}, out=tmp_path / "r",
                   quiet=True)
    assert res["status"] == "failed"
    assert "step 6" in res["reason"] and "t =" in res["reason"]
    assert "non-finite" in res["reason"] or "NaN" in res["reason"], res["reason"]
    with np.load(tmp_path / "r" / "checkpoint.npz") as z:
        assert np.all(np.isfinite(z["p_x"]))


def test_a_finished_run_is_extended_from_its_end(tmp_path):
    """With checkpoints on, a run that finishes writes its end state too, so `sphehd resume
    DIR --t-end T` continues from the end, not from the last periodic checkpoint."""
    rd = tmp_path / "tg"
    first = run_case(CASE[0], {**CASE[1], "t_end": 0.1}, out=rd, quiet=True,
                     checkpoint_every=1000)
    assert first["steps"] < 1000            # no periodic checkpoint was due
    ext = resume_run(rd, t_end=0.2, quiet=True)
    assert ext["status"] == "ok" and abs(ext["sim_time"] - 0.2) < 1e-12
    log = (rd / "run.log").read_text()
    assert f"at step {first['steps']}, t = 0.1" in log
    assert ext["steps"] > first["steps"]


def test_resume_with_t_end_runs_past_a_met_stop_criterion(tmp_path, monkeypatch):
    """A run that ended on its stop criterion (ehd_drop's steady test), resumed with an
    explicit --t-end, runs to that time; resumed without one, it stays stopped."""
    from sphehd.cases import ehd_drop
    rd = tmp_path / "drop"
    first = run_case("ehd_drop", {"resolution": 32, "t_end": 0.6}, out=rd, quiet=True,
                     checkpoint_every=1000)
    assert first["status"] == "ok" and abs(first["sim_time"] - 0.6) < 1e-12
    monkeypatch.setattr(ehd_drop, "steady_test", lambda sim: True)   # "already steady"
    same = resume_run(rd, quiet=True)
    assert same["steps"] == first["steps"]
    ext = resume_run(rd, t_end=0.9, quiet=True)
    assert abs(ext["sim_time"] - 0.9) < 1e-12 and ext["steps"] > first["steps"]
    assert "continues to t = 0.9 s without it" in (rd / "run.log").read_text()
