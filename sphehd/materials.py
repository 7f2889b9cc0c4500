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


#: property ratios the linear systems carry in double precision: at cond_b = 2e-232
#: against cond_d = 0.46 the potential matrix loses its coarse diagonals to underflow
RATIO_RANGE = (1e-6, 1e6)


def dielectric_pair(base, given, mode="leaky", what="preset", hint=""):
    """(eps_d, cond_d, eps_b, cond_b, gamma, overridden keys) of a drop in a bulk from the
    ``base`` values of those five keys (a preset; None where it has none) and the
    ``given`` ones (a dict over eps_d, cond_d, eps_b, cond_b, S, R_ratio, gamma; None:
    not given). S = eps_d/eps_b and R_ratio = cond_d/cond_b give the drop's values from
    the bulk's (SPEC 11). ConfigError names the parameter when the set is incomplete or
    contradictory, when a leaky dielectric (``mode``) has no conductivity, or when a
    ratio is outside :data:`RATIO_RANGE`."""
    from .params import ConfigError
    names = ("eps_d", "cond_d", "eps_b", "cond_b", "gamma")
    vals = dict(zip(names, base))
    overridden = [k for k in ("eps_b", "cond_b", "gamma") if given.get(k) is not None]
    vals.update({k: given[k] for k in overridden})
    S, Rr = given.get("S"), given.get("R_ratio")
    if S is not None or Rr is not None:
        if S is None or Rr is None:
            raise ConfigError("parameters 'S' and 'R_ratio' go together: give both "
                              f"or neither (S = {S!r}, R_ratio = {Rr!r})")
        if given.get("eps_d") is not None or given.get("cond_d") is not None:
            raise ConfigError("give either 'S' and 'R_ratio' or 'eps_d' and 'cond_d', not "
                              "both (SPEC 11)")
        vals.update(eps_d=S * vals["eps_b"], cond_d=Rr * vals["cond_b"])
        overridden += ["S", "R_ratio"]
    else:
        for k in ("eps_d", "cond_d"):
            if given.get(k) is not None:
                vals[k] = given[k]
                overridden.append(k)
    missing = [k for k in names if vals[k] is None]
    if missing:
        raise ConfigError(f"{what}: parameter(s) {', '.join(missing)} must be given{hint}")
    if mode == "leaky":
        for k in ("cond_d", "cond_b"):
            if vals[k] <= 0:
                raise ConfigError(f"parameter {k!r} = {vals[k]!r} S/m: a leaky dielectric "
                                  "needs a conductivity > 0; for perfect dielectrics (no "
                                  "conduction) use mode=perfect")
    # a perfect dielectric's conductivities do not enter
    pairs = [("eps_d", "eps_b", "S = eps_d/eps_b")]
    if mode == "leaky":
        pairs.insert(0, ("cond_d", "cond_b", "R = cond_d/cond_b"))
    for a, b, ratio_name in pairs:
        ratio = vals[a] / vals[b]
        if not (RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1]):
            raise ConfigError(f"parameters {a!r} and {b!r}: {ratio_name} = {ratio:.3g} is "
                              f"outside the allowed range [{RATIO_RANGE[0]:g}, "
                              f"{RATIO_RANGE[1]:g}]")
    return (*(vals[k] for k in names), overridden)
