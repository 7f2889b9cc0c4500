"""sphehd: incompressible SPH for two-phase flows with surface tension, thermocapillary
forces and leaky-dielectric electrohydrodynamics."""
__version__ = "0.1.0"

from .params import ConfigError  # noqa: E402


def load(run_dir):
    """Metrics, series and snapshots of a run folder (see :func:`sphehd.output.load`)."""
    from .output import load as _load
    return _load(run_dir)
