"""TOML parameter files -> frozen, validated dataclasses: the machinery every loader of the project uses.

``read_toml`` reads a file (every failure a :class:`ConfigError` naming it), ``build`` turns a table into a
dataclass checking names, types and finiteness and then runs the dataclass's ``validate``; ``load_table`` does
both for one top-level table; ``require`` is the one check helper of every ``validate``;
``defaults_disagreeing`` keeps dataclass defaults equal to the shipped files (one source of truth, guarded by
the config tests).  The parameter records themselves live in :mod:`gnc.config` (on-board) and in the
``ground_sim``/``flight_sw`` loaders.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

__all__ = ["ConfigError", "data_path", "read_toml", "build", "load_table", "require", "defaults_disagreeing"]

class ConfigError(ValueError):
    """A parameter file is malformed; the message names the file and the field."""


# ----------------------------------------------------------------------------------------------- machinery
def data_path(name: str, package: str = "gnc") -> Path:
    """Path of a data file shipped with ``package`` (``gnc/data/<name>``)."""
    return Path(str(resources.files(package) / "data" / name))


def read_toml(path: str | Path) -> dict:
    """The tables of the TOML file ``path``; every failure is a :class:`ConfigError` naming the file (missing,
    a directory, unreadable, not UTF-8, not TOML -- guarded by ``tests/fuzz/test_fuzz_parameter_files.py``)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a parameter file")
    if not path.is_file():
        raise ConfigError(f"parameter file not found: {path}")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the parameter file ({exc.strerror or exc})") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: nested too deeply") from None


def _coerce(value: Any, tp: Any, where: str):
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
        return build(tp, value, where)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected an array, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is typing.Union:  # Optional[X]
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], where)
    raise TypeError(f"unsupported field type {tp!r} at {where}")


def build(cls, table: Mapping[str, Any], where: str = ""):
    """Build dataclass ``cls`` from a TOML table, checking names and types; then run its ``validate``."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where or cls.__name__}: expected a table, got {type(table).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(table) - set(fields)
    if unknown:
        raise ConfigError(f"{where or cls.__name__}: unknown field(s) {sorted(unknown)}; "
                          f"expected {sorted(fields)}")
    kwargs = {}
    for name, f in fields.items():
        path = f"{where}.{name}" if where else name
        if name in table:
            kwargs[name] = _coerce(table[name], hints[name], path)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{path}: missing required field")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        try:
            check()
        except ConfigError as exc:
            raise ConfigError(f"{where + ': ' if where else ''}{exc}") from None
    return obj


def load_table(cls, path, section: str, extra_ok=()):
    """Load top-level table ``[section]`` of the TOML file ``path`` into dataclass ``cls`` (validated; errors
    name the file and the dotted field; a top-level table other than ``section`` and ``extra_ok`` is an error)."""
    raw = read_toml(path)
    if section not in raw:
        raise ConfigError(f"{path}: missing top-level table [{section}]")
    extra = set(raw) - {section} - set(extra_ok)
    if extra:
        raise ConfigError(f"{path}: unknown top-level table(s) {sorted(extra)}")
    try:
        return build(cls, raw[section], section)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def require(cond: bool, msg: str) -> None:
    """Raise :class:`ConfigError` with ``msg`` (``"field: what is wrong"``) unless ``cond``: the one check
    helper of every ``validate`` in the project.

    Parameters
    ----------
    cond : the condition that must hold
    msg : the error message, starting with the field's name

    Raises
    ------
    ConfigError
    """
    if not cond:
        raise ConfigError(msg)


def defaults_disagreeing(cls, table: Mapping[str, Any], where: str = "") -> list[str]:
    """Where the dataclass ``cls`` (nested dataclasses included) and a TOML table give a parameter two values:
    ``"path: default D, file F"`` for every field with a default that differs from the table's value, and
    ``"path: required but absent"`` for a required field the table lacks.  Empty: one source of truth.

    Parameters
    ----------
    cls : a (frozen) dataclass of parameters
    table : the TOML table it is read from
    where : dotted prefix of the reported paths

    Returns
    -------
    list of str, one line per disagreement
    """
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = f"{where}.{f.name}" if where else f.name
        t = hints[f.name]
        if dataclasses.is_dataclass(t):
            out += defaults_disagreeing(t, table.get(f.name, {}), path)
            continue
        has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        if f.name not in table:
            if not has_default:
                out.append(f"{path}: required but absent")
            continue
        if not has_default:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        value = _coerce(table[f.name], t, path)
        if value != default:
            out.append(f"{path}: default {default!r}, file {value!r}")
    return out
