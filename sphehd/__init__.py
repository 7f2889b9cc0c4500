"""sphehd: incompressible SPH for two-phase flows with surface tension, thermocapillary
forces and leaky-dielectric electrohydrodynamics."""
import os as _os

# Numba's OpenMP threads spin between parallel regions by default; with a second
# process on the machine (a sweep, a test runner, a notebook kernel) that made steps up to
# 5x slower on 2 cores. Passive waiting costs nothing measurable in a single process.
# Set before Numba starts its thread pool; a user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

from .params import ConfigError  # noqa: E402

__all__ = ["ConfigError", "load", "__version__"]


def load(run_dir):
    """Metrics, series and snapshots of a run folder (see :func:`sphehd.output.load`)."""
    from .output import load as _load
    return _load(run_dir)
