"""Layering of the HIL code: flight_sw/hil imports gnc and flight_sw only, never ground_sim (checked on the
source, including imports inside functions)."""
from __future__ import annotations

import ast
from pathlib import Path

import flight_sw.hil

HIL_DIR = Path(flight_sw.hil.__file__).parent


def imported_modules(path: Path) -> set[str]:
    mods = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            mods.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            mods.add(node.module)
    return mods


def test_flight_sw_hil_never_imports_ground_sim():
    files = sorted(HIL_DIR.glob("*.py"))
    assert len(files) >= 5
    for f in files:
        bad = {m for m in imported_modules(f) if m.split(".")[0] in ("ground_sim", "bench")}
        assert not bad, f"{f.name} imports {sorted(bad)}"


def test_no_pickle_or_eval_in_the_codec():
    for name in ("packets.py", "link.py"):
        src = (HIL_DIR / name).read_text()
        mods = imported_modules(HIL_DIR / name)
        assert not {"pickle", "marshal", "shelve"} & mods
        tree = ast.parse(src)
        calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        assert not {"eval", "exec"} & calls
