"""Typed parameter specs, declared once per case and validated at the edge (SPEC 11).

A case's parameters are a frozen dataclass whose fields are made with :func:`param`
(default, unit, allowed range or choices, one-line doc). ``--set KEY=VALUE``, TOML case
files and Python keyword arguments all pass through :func:`resolve`, which converts
types, checks ranges and raises :class:`ConfigError` naming the key, the value and the
allowed range, before anything is compiled or stepped.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass


class ConfigError(ValueError):
    """Invalid input: names the parameter, the value given and what is allowed."""


@dataclass(frozen=True)
class Spec:
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False     # low < value (strict) instead of low <= value
    high_open: bool = False
    choices: tuple | None = None
    doc: str = ""
    kind: type | None = None   # the type of a parameter whose default is None

    def describe(self):
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.low is None else repr(self.low)
        hi = "inf" if self.high is None else repr(self.high)
        lb = "(" if (self.low_open or self.low is None) else "["
        rb = ")" if (self.high_open or self.high is None) else "]"
        return f"{lb}{lo}, {hi}{rb}"


def param(default, unit="", low=None, high=None, low_open=False, high_open=False,
          choices=None, doc="", kind=None):
    """A dataclass field carrying its :class:`Spec`. A parameter that may be left unset
    (it then falls back to a preset) has ``default=None`` and names its ``kind``; it reads
    ``None``, ``"none"`` or ``"preset"`` as unset, and any other value as ``kind``."""
    if default is None and kind is None:
        raise TypeError("a parameter with default None needs its kind")
    spec = Spec(unit=unit, low=low, high=high, low_open=low_open, high_open=high_open,
                choices=tuple(choices) if choices is not None else None, doc=doc,
                kind=kind)
    return dataclasses.field(default=default, metadata={"spec": spec})


def specs(cls) -> dict:
    return {f.name: (f, f.metadata.get("spec", Spec())) for f in dataclasses.fields(cls)}


UNSET = ("", "none", "preset")


def _convert(name, value, default, kind=None):
    if default is None:
        if value is None or (isinstance(value, str) and value.strip().lower() in UNSET):
            return None
        return _convert(name, value, kind())
    kind = type(default)
    try:
        if kind is bool:
            if isinstance(value, str):
                v = value.strip().lower()
                if v in ("1", "true", "yes", "on"):
                    return True
                if v in ("0", "false", "no", "off"):
                    return False
                raise ValueError
            if isinstance(value, (bool, int)) and value in (0, 1):
                return bool(value)
            raise ValueError
        if kind is int:
            if isinstance(value, bool):
                raise ValueError
            if isinstance(value, float):
                if not value.is_integer():
                    raise ValueError
                return int(value)
            if isinstance(value, str):
                fv = float(value)
                if not fv.is_integer():
                    raise ValueError
                return int(fv)
            return int(value)
        if kind is float:
            if isinstance(value, bool):
                raise ValueError
            return float(value)
        if kind is str:
            return str(value)
        if kind is tuple:
            if isinstance(value, str):
                parts = [s for s in value.replace("(", "").replace(")", "").split(",") if s.strip()]
                return tuple(float(s) for s in parts)
            return tuple(float(s) for s in value)
    except (TypeError, ValueError):
        raise ConfigError(f"parameter {name!r}: cannot read {value!r} as {kind.__name__}") \
            from None
    return value


def check(name, value, spec: Spec):
    if value is None and spec.kind is not None:
        return
    if spec.choices is not None:
        if value not in spec.choices:
            raise ConfigError(f"parameter {name!r} = {value!r} is not allowed; "
                              f"allowed: {spec.describe()}")
        return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"parameter {name!r} = {value!r} must be finite; "
                              f"allowed range {spec.describe()}")
        bad = False
        if spec.low is not None:
            bad |= value <= spec.low if spec.low_open else value < spec.low
        if spec.high is not None:
            bad |= value >= spec.high if spec.high_open else value > spec.high
        if bad:
            unit = f" {spec.unit}" if spec.unit else ""
            raise ConfigError(f"parameter {name!r} = {value!r}{unit} is out of range; "
                              f"allowed range {spec.describe()}{unit}")


def unknown_key(name, known, what="parameter"):
    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"unknown {what} {name!r}{hint} (known: {', '.join(sorted(known))})")


def resolve(cls, overrides: dict | None = None):
    """Instance of dataclass ``cls`` with ``overrides`` converted and range-checked."""
    overrides = dict(overrides or {})
    table = specs(cls)
    kw = {}
    for key, value in overrides.items():
        if key not in table:
            raise unknown_key(key, table)
        f, spec = table[key]
        kw[key] = _convert(key, value, f.default, spec.kind)
    obj = cls(**kw)
    for key, (f, spec) in table.items():
        check(key, getattr(obj, key), spec)
    validate = getattr(obj, "validate", None)
    if callable(validate):
        validate()
    return obj


def as_dict(obj) -> dict:
    out = {}
    for k, v in dataclasses.asdict(obj).items():
        out[k] = list(v) if isinstance(v, tuple) else v
    return out
