"""TOML case files (``sphehd run --config case.toml``), read with the standard library's
tomllib. A case file names the case and sets parameters; the same validation as
``--set`` applies::

    case = "lid_cavity"
    [params]
    resolution = 40
    t_end = 20.0
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from .output import atomic_write_bytes
from .params import ConfigError


def read_case_file(path):
    """(case name or None, dict of parameter overrides) from a TOML case file."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(f"case file {str(path)!r} not found") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"case file {str(path)!r}: {e}") from None
    case = data.pop("case", None)
    params = dict(data.pop("params", {}))
    for k, v in data.items():
        if isinstance(v, dict):
            raise ConfigError(f"case file {str(path)!r}: unknown table [{k}] "
                              "(expected 'case' and [params])")
        params[k] = v
    return case, params


def write_case_file(path, case, params: dict):
    """Write a case file that ``read_case_file`` (and ``sphehd run --config``) accepts."""
    lines = [f'case = "{case}"', "", "[params]"]
    for k, v in params.items():
        if v is None:
            continue          # unset: the parameter's default (TOML has no null)
        if isinstance(v, bool):
            lines.append(f"{k} = {'true' if v else 'false'}")
        elif isinstance(v, (int, float)):
            lines.append(f"{k} = {v!r}")
        elif isinstance(v, (list, tuple)):
            lines.append(f"{k} = [{', '.join(repr(float(x)) for x in v)}]")
        else:
            lines.append(f'{k} = "{v}"')
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
