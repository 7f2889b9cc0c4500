"""Fluid properties and their per-particle arrays.

Each phase (index 0 bulk/continuous, 1 drop/dispersed) is one :class:`Fluid`. Symbols
follow SPEC conventions: ``rho`` density, ``mu`` dynamic viscosity, ``k`` thermal
conductivity, ``cp`` heat capacity, ``eps`` permittivity, ``cond`` electric conductivity.
Interfaces enter only through the harmonic inter-particle means of the operators.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class Fluid:
    rho: float
    mu: float
    k: float = 0.0
    cp: float = 0.0
    eps: float = 0.0
    cond: float = 0.0


def property_array(fluids, phase, name):
    """Per-particle array of property ``name`` from each particle's phase."""
    table = np.array([getattr(f, name) for f in fluids], dtype=np.float64)
    return table[phase]


def property_names():
    return [f.name for f in fields(Fluid)]
