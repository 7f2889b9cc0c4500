"""Errors raised while a run is going on (input errors are :class:`sphehd.ConfigError`)."""
from __future__ import annotations

import numpy as np

from .linalg import SolverError
from .params import ConfigError


class SimulationError(RuntimeError):
    """A run went wrong: says what, at which step and time, and where."""

    def __init__(self, what, step=None, t=None, index=None, position=None):
        self.what = what
        self.step = step
        self.t = t
        self.index = index
        self.position = None if position is None else np.asarray(position).tolist()
        where = ""
        if index is not None:
            pos = ", ".join(f"{c:.6g}" for c in self.position) if self.position else ""
            where = f" at particle {index} ({pos})"
        when = ""
        if step is not None:
            when = f" in step {step}, t = {t:.6g} s"
        super().__init__(f"{what}{where}{when}")


__all__ = ["SimulationError", "SolverError", "ConfigError"]
