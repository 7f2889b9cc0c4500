"""Validation cases, one module each, all with the same contract (DESIGN; SPEC 11):
``Params`` (frozen dataclass of typed specs, paper defaults), ``build(params, numerics)``
-> Simulation, ``reference(params)`` -> dict, ``measure(sim)`` -> dict, ``TOLERANCES``,
``REFERENCE_LENGTH`` and ``TIME_DEPENDENT``."""
from __future__ import annotations

import importlib

from ..params import unknown_key

CASES = ("poiseuille", "couette", "taylor_green", "lid_cavity", "hydrostatic", "laplace",
         "hysing", "bubble_breakup", "ehd_layers", "ehd_cylinder",
         "ehd_drop", "ehd_couette", "marangoni_static", "tc_migration", "ehd_tc")


def get_case(name):
    if name not in CASES:
        raise unknown_key(name, CASES, what="case")
    return importlib.import_module(f"{__name__}.{name}")
