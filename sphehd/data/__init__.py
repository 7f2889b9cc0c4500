"""Reference series shipped with the package (sources in ``README.md`` beside this file).

>>> from sphehd import data
>>> t, D = data.load("ehd_drop_sd1_basilisk_64cells").T
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DIR = Path(__file__).resolve().parent


def names() -> list[str]:
    """The names of the shipped series (file stems)."""
    return sorted(p.stem for p in DIR.glob("*.csv"))


def path(name: str) -> Path:
    """The CSV file of series ``name`` (a stem from :func:`names`, ``.csv`` optional)."""
    p = DIR / (name if name.endswith(".csv") else name + ".csv")
    if not p.is_file():
        raise FileNotFoundError(f"no reference series {name!r}; shipped: {', '.join(names())}")
    return p


def load(name: str) -> np.ndarray:
    """Series ``name`` as an array of shape (rows, columns); the columns are named in the
    file's first line (``columns(name)``)."""
    return np.genfromtxt(path(name), delimiter=",", comments="#")


def columns(name: str) -> list[str]:
    """The column names of series ``name``, from its comment line."""
    head = path(name).read_text().splitlines()[0].lstrip("# ")
    return head.split()[0].split(",")
