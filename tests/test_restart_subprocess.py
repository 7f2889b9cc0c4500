"""Ctrl-C and resume through the command line give bitwise the uninterrupted run.

Each case runs three times as ``python -m sphehd``: once uninterrupted, once stopped by
SIGINT part-way (the CLI writes a checkpoint at the step it stops on and exits 130) and
then continued with ``sphehd resume``. The resumed run's ``final.npz`` (every particle
array), ``series.csv`` and metrics must equal the uninterrupted run's exactly. The cases
cover each kind of state a checkpoint has to carry: two phases with gravity (hysing),
the ghost-fluid potential solver and the electric time-step bound (ehd_drop), the
implicit heat and viscous solvers next to the potential (ehd_tc) and a periodic box
(taylor_green). A last test, in process, covers the simulation's blow-up watch, which
only a failing step reads.
"""
import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sphehd.output import read_series_csv

CHECKPOINT_EVERY = 3

#: case, --set values: tiny sizes, 20-60 steps each, so SIGINT after the first periodic
#: checkpoint (step 3) arrives long before the end
CASES = {
    "hysing": ("hysing", ["resolution=16", "t_end=0.5"]),
    # a strong field in the Stokes regime: the electric force bounds every step but
    # the first (ElectricField.max_dt, from the last step's force)
    "ehd_drop_ghost_fluid": ("ehd_drop", ["resolution=24", "L_over_R=4", "t_end=2.2",
                                          "steady_stop=false", "E0=16", "mu_d=10",
                                          "mu_b=10", "potential_operator=ghost_fluid"]),
    "ehd_tc_implicit": ("ehd_tc", ["resolution=32", "t_end=0.035", "heat_implicit=true",
                                   "viscous_implicit=true"]),
    "taylor_green": ("taylor_green", ["resolution=16", "t_end=1.0"]),
}


def _cli(*args):
    return [sys.executable, "-m", "sphehd", *args]


def _run_args(case, sets, out):
    cmd = ["run", case, "--out", str(out), "--quiet", "--checkpoint-every",
           str(CHECKPOINT_EVERY), "--log-every", "1"]
    for s in sets:
        cmd += ["--set", s]
    return _cli(*cmd)


def _check(cmd, timeout=300):
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(cmd)} exited {res.returncode}:\n{res.stderr}"
    return res


def _interrupt(cmd, out, timeout=300):
    """Start ``cmd``, send SIGINT once its first periodic checkpoint exists; return the
    exit code."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + timeout
    try:
        while not (out / "checkpoint.npz").exists() and proc.poll() is None:
            if time.time() > deadline:
                raise AssertionError(f"no checkpoint from {' '.join(cmd)} in {timeout} s")
            time.sleep(0.01)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


def _same(a, b):
    """Equality of JSON values with NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _assert_same_final(a, b):
    """Every array of the two run folders' final.npz is bitwise the same."""
    with np.load(a / "final.npz") as za, np.load(b / "final.npz") as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:
            assert np.array_equal(za[k], zb[k]), f"final.npz {k!r} differs"


@pytest.mark.parametrize("name", list(CASES))
def test_sigint_and_resume_give_the_uninterrupted_run_bitwise(tmp_path, name):
    """A run stopped by SIGINT after its first checkpoint and continued with ``sphehd
    resume`` ends with the uninterrupted run's final.npz (positions, velocities,
    pressure, density, volume, mass, phase, ids and every field), series.csv and
    metrics, bitwise."""
    case, sets = CASES[name]
    a, b = tmp_path / "A", tmp_path / "B"
    _check(_run_args(case, sets, a))
    rc, err = _interrupt(_run_args(case, sets, b), b)
    assert rc == 130, f"the interrupted run exited {rc}, not 130:\n{err}"
    mb = json.loads((b / "metrics.json").read_text())
    ma = json.loads((a / "metrics.json").read_text())
    assert mb["interrupted"] and "SIGINT" in mb["reason"]
    assert 0 < mb["steps"] < ma["steps"]
    with np.load(b / "checkpoint.npz") as z:
        assert int(z["m_step_count"]) == mb["steps"]
    _check(_cli("resume", str(b), "--quiet"))
    mb = json.loads((b / "metrics.json").read_text())
    assert mb["status"] == ma["status"] == "ok"
    assert mb["steps"] == ma["steps"] and mb["sim_time"] == ma["sim_time"]
    _assert_same_final(a, b)
    sa, sb = read_series_csv(a / "series.csv"), read_series_csv(b / "series.csv")
    assert list(sa) == list(sb)
    for k in sa:
        assert np.array_equal(sa[k], sb[k], equal_nan=True), f"series {k!r} differs"
    assert _same(ma["metrics"], mb["metrics"])
    assert _same([t["value"] for t in ma["tolerances"]],
                 [t["value"] for t in mb["tolerances"]])


def test_resumed_run_stops_on_a_blowup_where_the_uninterrupted_run_does(tmp_path,
                                                                         monkeypatch):
    """The blow-up watch (the first step's dt and the last steps' max |v|) is part of the
    checkpoint: a run resumed from step 20 stops on the same speed jump at step 25, with
    the same reason and last good state, as the run that was never stopped."""
    from sphehd.model import Model
    from sphehd.runner import resume_run, run_case
    from sphehd.simulation import Simulation
    step, done = Model.step, Simulation.done

    def jumping_step(self, dt=None, limiter=None):
        info = step(self, dt, limiter)
        if self.step_count == 25:
            self.particles.v *= 1000.0
            info.max_speed *= 1000.0
        return info

    def crashing(self):
        if self.model.step_count == 22:
            raise RuntimeError("simulated crash")
        return done(self)
    monkeypatch.setattr(Model, "step", jumping_step)
    args = ("taylor_green", {"resolution": 16, "t_end": 1.0})
    full = run_case(*args, out=tmp_path / "A", quiet=True, checkpoint_every=5)
    assert full["status"] == "failed" and "blow-up" in full["reason"]
    monkeypatch.setattr(Simulation, "done", crashing)
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_case(*args, out=tmp_path / "B", quiet=True, checkpoint_every=5)
    monkeypatch.setattr(Simulation, "done", done)
    resumed = resume_run(tmp_path / "B", quiet=True)
    assert resumed["status"] == "failed"
    assert resumed["reason"].replace(str(tmp_path / "B"), "") == \
        full["reason"].replace(str(tmp_path / "A"), "")
    _assert_same_final(tmp_path / "A", tmp_path / "B")
