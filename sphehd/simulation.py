"""Simulation: the clock, stop criteria and callbacks/writers on schedules.

``Simulation(model, stop_time)`` advances ``model`` with its stable time step, never
stepping past ``stop_time``; callbacks run every N steps or every T seconds of simulated
time (DESIGN principle 8, after Oceananigans' ``Simulation``). A case may add a
``stop_when(sim) -> bool`` criterion (e.g. a steady-state test).
"""
from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass

import numpy as np

from .errors import SimulationError


LANDING_STEPS = 10      # see Simulation._landing_dt


@dataclass
class Callback:
    fn: object
    every_steps: int = 0
    every_time: float = 0.0
    name: str = ""
    next_time: float = 0.0


class Simulation:
    """Advances ``model`` to ``stop_time`` (see the module docstring).

    Besides the clock and its criteria a simulation holds what a case built it with and
    what the writers read: ``params`` (the case's parameters), ``case_data`` (a dict the
    case fills with what its recorders and ``measure`` read, e.g. the drop's centre and
    initial area), ``notes`` (lines for the head of run.log), ``tables`` (name -> table of
    extra CSV outputs), ``contours`` (interface contours over time, or None) and ``log``
    (the run's logger, or None).
    """

    __slots__ = ("model", "stop_time", "max_steps", "stop_when", "callbacks", "series",
                 "wall_s", "stopped_by", "progress", "dt_first", "dt_floor", "speed_jump",
                 "params", "case_data", "notes", "tables", "contours", "log",
                 "_interrupted", "_speeds")

    def __init__(self, model, stop_time, max_steps=None, stop_when=None, params=None):
        self.model = model
        self.stop_time = float(stop_time)
        self.max_steps = max_steps
        self.stop_when = stop_when
        self.callbacks: list[Callback] = []
        self.series: dict = {}
        self.wall_s = 0.0
        self.stopped_by = None
        self.progress = None        # object with update(t) and close(), e.g. a tqdm bar
        self.dt_first = None
        self.dt_floor = 1e-3       # stop when dt falls below this fraction of the first dt
        self.speed_jump = 20.0     # stop when max |v| jumps above this multiple of its
        #                            median over the last 20 steps (a blow-up)
        self.params = params
        self.case_data: dict = {}
        self.notes: list[str] = []
        self.tables: dict = {}
        self.contours: dict | None = None
        self.log = None
        self._interrupted = None      # name of the signal that asked to stop
        self._speeds = []

    def add_callback(self, fn, every_steps=0, every_time=0.0, name=""):
        """Call ``fn(sim)`` every ``every_steps`` steps or ``every_time`` simulated seconds
        (and once at the start)."""
        if not every_steps and not every_time:
            every_steps = 1
        self.callbacks.append(Callback(fn, every_steps, every_time, name or fn.__name__,
                                       self.model.time))

    def record(self, **values):
        """Append values to named time series (collected in ``series.csv``). A series
        that appears later than the others (a run resumed from a checkpoint written
        before the case recorded it) is padded with NaN at its start, so every series
        stays aligned with ``t``."""
        n = max((len(v) for v in self.series.values()), default=0)
        for k, v in values.items():
            col = self.series.get(k)
            if col is None:
                col = self.series[k] = [np.nan] * n
            col.append(float(v))

    def _run_callbacks(self, force=False):
        m = self.model
        for cb in self.callbacks:
            due = force
            if cb.every_steps and m.step_count % cb.every_steps == 0:
                due = True
            if cb.every_time and m.time >= cb.next_time - 1e-12 * max(1.0, abs(cb.next_time)):
                due = True
                while cb.next_time <= m.time + 1e-12 * max(1.0, abs(m.time)):
                    cb.next_time += cb.every_time
            if due:
                cb.fn(self)

    def done(self):
        m = self.model
        eps = 1e-12 * max(1.0, self.stop_time)
        if m.time >= self.stop_time - eps:
            self.stopped_by = "stop_time"
            return True
        if self.max_steps is not None and m.step_count >= self.max_steps:
            self.stopped_by = "max_steps"
            return True
        if self.stop_when is not None and self.stop_when(self):
            self.stopped_by = "stop_when"
            return True
        return False

    def run(self):
        """Advance to the stop time. Ctrl-C (SIGINT) and SIGTERM (``kill``, a batch
        scheduler's time limit) are honoured between steps: the step under way completes
        and KeyboardInterrupt is raised with the state consistent, so the caller can write
        a checkpoint."""
        m = self.model
        t0 = time.perf_counter()
        if m.step_count == 0:
            self._run_callbacks(force=True)
        old = {}
        if threading.current_thread() is threading.main_thread():
            def handler(signum, frame):
                self._interrupted = signal.Signals(signum).name
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, handler)
        try:
            while not self.done():
                if self._interrupted:
                    name, self._interrupted = self._interrupted, None
                    raise KeyboardInterrupt(f"{name} at step {m.step_count}, "
                                            f"t = {m.time:.6g} s")
                dt, limiter = m.stable_dt()
                if self.dt_first is None:
                    self.dt_first = dt
                elif dt < self.dt_floor * self.dt_first:
                    raise SimulationError(
                        f"time step collapsed to {dt:.3e} s ({limiter} bound; first step "
                        f"{self.dt_first:.3e} s): the run is blowing up",
                        step=m.step_count + 1, t=m.time)
                dt, limiter = self._landing_dt(dt, limiter)
                saved = m.save_point()
                info = m.step(dt, limiter)
                self._check_blowup(info, saved)
                self._run_callbacks()
                if self.progress is not None:
                    self.progress.update(m.time)
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)
            self.wall_s += time.perf_counter() - t0
            if self.progress is not None:
                self.progress.close()
        return self

    def _landing_dt(self, dt, limiter):
        """Within the last ``LANDING_STEPS`` steps, the stable dt shortened to
        ``remaining / ceil(remaining / dt)``: those steps are equal, so the run lands on
        stop_time without a short last step. The pressure of a projection step depends on
        dt (the divergence left in v^n enters as div v^n / dt, the density terms as
        1/dt^2): a last step at 0.65 dt moved the Laplace jump at resolution 60 from 1.03
        to 0.86 in the final sample. Shortening every step instead (one change of at most
        dt/remaining each) moved the Taylor-Green 50 decay-rate error from 1.52 to 2.31 %:
        these results depend on dt at the percent level, so only the landing is touched."""
        remaining = self.stop_time - self.model.time
        if dt >= remaining:
            return remaining, limiter + "+stop"
        n = int(np.ceil(remaining / dt * (1.0 - 1e-12)))
        if n > LANDING_STEPS:
            return dt, limiter
        return remaining / n, limiter

    def _check_blowup(self, info, saved):
        """After a step: a jump of max |v| puts back the state before the step (``saved``,
        :meth:`sphehd.model.Model.save_point`), so the failure checkpoint holds the last
        good state, and raises."""
        vmax = info.max_speed
        hist = self._speeds
        if len(hist) >= 20:
            ref = float(np.median(hist[-20:]))
            if ref > 0 and vmax > self.speed_jump * ref:
                m = self.model
                step, t = m.step_count, m.time
                i = int(np.argmax((m.particles.v**2).sum(axis=1)))
                pos = m.particles.x[i].copy()
                m.restore_point(saved)
                raise SimulationError(
                    f"blow-up: max |v| jumped to {vmax:.3e} m/s, {vmax / ref:.0f} times its "
                    f"median over the last 20 steps ({ref:.3e})", step=step, t=t, index=i,
                    position=pos)
        hist.append(vmax)
        if len(hist) > 200:
            del hist[:100]

    def series_arrays(self):
        return {k: np.asarray(v) for k, v in self.series.items()}

    # -- checkpoint state ---------------------------------------------------------------
    def state(self) -> dict:
        """The blow-up watch's history (the first step's dt, NaN before it, and the
        recent max |v|), which decides whether a later step stops the run."""
        return {"dt_first": np.nan if self.dt_first is None else self.dt_first,
                "speeds": np.asarray(self._speeds, dtype=np.float64)}

    def set_state(self, st: dict) -> None:
        dt = float(st["dt_first"])
        self.dt_first = None if np.isnan(dt) else dt
        self._speeds = [float(v) for v in np.asarray(st["speeds"])]
