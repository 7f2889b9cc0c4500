"""sphehd: incompressible SPH for two-phase flows with surface tension, thermocapillary
forces and leaky-dielectric electrohydrodynamics."""
__version__ = "0.1.0"

from .params import ConfigError  # noqa: E402
