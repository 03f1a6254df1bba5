"""Helpers of the fuzz suites: a TOML writer and field-by-field mutations of the shipped parameter files.

The writer emits every top-level table as one line of inline tables (valid TOML 1.0 for any nesting, arrays
of tables included), so a mutated document is always syntactically valid TOML unless a mutation breaks the
text on purpose (``syntax``, ``binary``).
"""
from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k, ensure_ascii=False)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(str(k))} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dumps(doc: dict) -> str:
    """TOML text of ``doc`` (one ``key = value`` line per top-level key)."""
    return "".join(f"{_key(str(k))} = {_value(v)}\n" for k, v in doc.items())


def load(path: str | Path) -> dict:
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def leaf_paths(doc, prefix=()) -> list[tuple]:
    """Every key path of ``doc`` (tables, leaves, list items of arrays of tables), depth first."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            p = prefix + (k,)
            out.append(p)
            out.extend(leaf_paths(v, p))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            if isinstance(v, (dict, list)):
                out.extend(leaf_paths(v, prefix + (i,)))
    return out


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _copy(doc):
    return json.loads(json.dumps(doc, allow_nan=True))


#: mutations of one field (the value at a path); each returns the new value or ``DELETE``
DELETE = object()


def _neg(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return -1.0
    return -abs(v) - (1 if isinstance(v, int) else 1.0)


MUTATIONS = {
    "type_str": lambda v: "oops",
    "type_bool": lambda v: True,
    "type_list": lambda v: [1, "two", 3.0],
    "type_table": lambda v: {"x": 1},
    "nan": lambda v: math.nan,
    "inf": lambda v: math.inf,
    "-inf": lambda v: -math.inf,
    "negative": _neg,
    "zero": lambda v: 0 if isinstance(v, int) and not isinstance(v, bool) else 0.0,
    "huge": lambda v: 10 ** 30 if isinstance(v, int) and not isinstance(v, bool) else 1e300,
    "tiny": lambda v: 1e-300,
    "missing": lambda v: DELETE,
    "empty_list": lambda v: [],
    "long_list": lambda v: (list(v) * 3 + [1.0]) if isinstance(v, list) else [v] * 5,
    "list_nan": lambda v: ([math.nan] + list(v[1:])) if isinstance(v, list) and v else [math.nan],
    "empty_str": lambda v: "",
    "unicode": lambda v: "\u00e9\u4e2d\U0001F680",
}


def mutate(doc: dict, path: tuple, kind: str) -> dict:
    """A copy of ``doc`` with the value at ``path`` mutated by ``MUTATIONS[kind]`` (or, for ``extra``, an
    unknown key added to the table at ``path``; for ``wrong_table``, the table replaced by a number)."""
    new = _copy(doc)
    parent, key = _get(new, path[:-1]), path[-1]
    if kind == "extra":
        target = parent[key] if isinstance(parent[key], dict) else parent
        target["bogus_field_xyz"] = 1.0
        return new
    if kind == "wrong_table":
        parent[key] = 3.0
        return new
    v = MUTATIONS[kind](parent[key])
    if v is DELETE:
        if isinstance(parent, list):
            parent.pop(key)
        else:
            del parent[key]
    else:
        parent[key] = v
    return new


KINDS = sorted(MUTATIONS) + ["extra", "wrong_table"]
#: whole-file breakages (text level)
TEXT_BREAKS = ("empty", "binary", "syntax", "truncate", "top_extra", "bom_latin1", "duplicate_key")


def break_text(text: str, kind: str) -> bytes:
    """The file's bytes broken at the text level."""
    if kind == "empty":
        return b""
    if kind == "binary":
        return b"\x00\xff\xfe\x80garbage\x81\n"
    if kind == "syntax":
        return (text + "\n[unclosed\nx = = 1\n").encode()
    if kind == "truncate":
        return text.encode()[: max(1, len(text) // 2)]
    if kind == "top_extra":
        return (text + "\n[bogus_table_xyz]\na = 1\n").encode()
    if kind == "bom_latin1":
        return ("# caf\u00e9\n" + text).encode("latin-1", errors="replace")
    if kind == "duplicate_key":      # a table declared twice
        heads = [ln for ln in text.splitlines() if ln.startswith("[") and not ln.startswith("[[")]
        return (text + "\n" + (heads[0] if heads else "a = 1\na = 2") + "\n").encode()
    raise ValueError(kind)
