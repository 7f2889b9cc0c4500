"""Checkpoint and restart.

A checkpoint holds everything the next steps depend on, so a resumed run gives bitwise
the same particle arrays as the uninterrupted one (SPEC 12): it is the union of each
object's state (DESIGN principle 14): the particle arrays; the model's
(:meth:`sphehd.model.Model.state`: the clock, the PPE solver's warm start and AMG
hierarchy, and each term's ``state()``: its solvers', the re-lay under way, what else a
later step reads); the simulation's blow-up watch
(:meth:`sphehd.simulation.Simulation.state`), the callbacks' next due times, the
recorded series and contours. It is written atomically (temporary file, then ``os.replace``): the
previous checkpoint stays readable until the new one is complete.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .output import _jsonable, atomic_savez, contour_arrays, contours_from_arrays
from .state import Particles

CHECKPOINT = "checkpoint.npz"


def write_checkpoint(sim, path, meta: dict):
    m = sim.model
    arrays = {}
    for k, a in m.particles.arrays().items():
        arrays["p_" + k] = a
    for k, v in m.state().items():
        arrays["m_" + k] = np.asarray(v)
    for k, v in sim.series.items():
        arrays["s_" + k] = np.asarray(v, dtype=np.float64)
    for k, v in sim.state().items():
        arrays["sim_" + k] = np.asarray(v)
    if sim.contours is not None:
        arrays.update(contour_arrays(sim.contours))
    meta = dict(meta, callbacks_next_time=[cb.next_time for cb in sim.callbacks],
                series_keys=list(sim.series))
    arrays["meta"] = np.array(json.dumps(meta, default=_jsonable))
    atomic_savez(path, **arrays)


def read_meta(path) -> dict:
    with np.load(path) as z:
        return json.loads(str(z["meta"]))


def restore(sim, path):
    """Put the state of checkpoint ``path`` into a freshly built ``sim``."""
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        parts = Particles.from_arrays({k[2:]: z[k] for k in z.files if k.startswith("p_")})
        mstate = {k[2:]: z[k] for k in z.files if k.startswith("m_")}
        series = {k: z["s_" + k].tolist() for k in meta["series_keys"]}
        sstate = {k[4:]: z[k] for k in z.files if k.startswith("sim_")}
        contours = contours_from_arrays(z, "c_") if "c_times" in z.files else None
    m = sim.model
    m.particles = parts
    m._props = {}
    m.set_state(mstate)
    sim.series = series
    if sstate:                 # absent from checkpoints of earlier versions
        sim.set_state(sstate)
    if contours is not None:
        sim.contours = contours
    for cb, t in zip(sim.callbacks, meta["callbacks_next_time"]):
        cb.next_time = float(t)
    return meta


def checkpoint_path(run_dir):
    return Path(run_dir) / CHECKPOINT
