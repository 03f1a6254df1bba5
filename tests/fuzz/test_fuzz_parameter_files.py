"""Fuzz: every parameter file the CLI takes, mutated field by field (issue 16, "fuzz suites").

Each example writes a mutated copy of a shipped file (wrong types, NaN/inf, negative, zero, huge, tiny,
missing, extra, wrong tables, broken lists, broken text) and loads it in-process.  The loader must either
accept it (a valid file) or raise ``ConfigError`` with ONE line that names the file -- and, for a rejected
field mutation, a part of the field's dotted path.  Any other exception (a traceback for the user), or a
loader that takes longer than the alarm, fails the test.  Accepted gnc files are also built into a
``GuidanceProblem`` and its initial state is checked by the guidance core's validation (no exception).

About 1300 generated files per run (12 file kinds x 100 examples, plus every text breakage of every kind).
``RLV_FUZZ_RANDOM=1`` draws new examples each run (default: derandomized, the same examples in CI).
"""
from __future__ import annotations

import os
import signal
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_toml as ft
from gnc.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("RLV_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=os.environ.get("RLV_FUZZ_RANDOM") != "1",
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.filter_too_much], database=None)


def _gnc_problem(kind):
    """Loader of a gnc file that also builds the guidance problem from it (the other files shipped)."""
    def load(path):
        from gnc.guidance.problem import GuidanceProblem
        from gnc.guidance.validation import validate_solve_inputs
        pr = GuidanceProblem.from_files("LosslessTime2", **{kind: path})
        x0, q0_fixed = pr.initial_state()
        validate_solve_inputs(pr, x0, q0_fixed)      # a reason or "": never raises
        return pr
    return load


def _fly_replay(scenario_path):
    """Build the replay plant of ``scenario_path`` and step it 50 ticks (a defined ending -- an event, a
    non-finite state -- is fine; an exception other than ConfigError is not)."""
    from ground_sim.replay import build_plant, load_commands, load_replay_scenario
    sc, spath = load_replay_scenario(scenario_path)
    cmd = load_commands(ROOT / "ground_sim/data/replay_default_commands.csv").command(0)
    plant = build_plant(sc, spath, cmd)
    for _ in range(50):
        if plant.done:
            break
        plant.step(cmd)
    return plant


def _replay(path):
    return _fly_replay(path)


def _plant(path):
    from ground_sim.plant.config import load_plant_config
    load_plant_config(path)
    scen = ft.load(ROOT / "ground_sim/data/replay_default.toml")
    scen["replay"]["plant_file"] = str(path)
    scen["replay"]["commands_file"] = ""
    # the replay scenario that carries this plant file goes to a scratch folder, never beside a shipped file
    with tempfile.TemporaryDirectory() as scratch:
        sp = Path(scratch) / (path.stem + "_replay.toml")
        sp.write_text(ft.dumps(scen))
        return _fly_replay(sp)


def _dispersions(path):
    from ground_sim.montecarlo.dispersions import load_campaign_file
    return load_campaign_file(path)


def _profile(path):
    from ground_sim.hil.faults import load_profile
    return load_profile(path)


def _fsw(path):
    from flight_sw.params import load_fsw
    return load_fsw(path)


def _control(path):
    from gnc.control.params import load_control
    return load_control(path)


def _gains(path):
    from gnc.control.params import load_gains
    return load_gains(path)


def _sil_scenario(path):
    from ground_sim.sil import load_sil_scenario
    return load_sil_scenario(path)


#: file kind -> (shipped file, loader)
KINDS = {
    "vehicle": ("gnc/data/vehicle.toml", _gnc_problem("vehicle")),
    "environment": ("gnc/data/environment.toml", _gnc_problem("environment")),
    "scenario": ("gnc/data/scenario_table2.toml", _gnc_problem("scenario")),
    "guidance": ("gnc/data/guidance.toml", _gnc_problem("guidance")),
    "plant": ("ground_sim/data/plant.toml", _plant),
    "dispersions": ("ground_sim/data/dispersions_default.toml", _dispersions),
    "fault_profile": ("ground_sim/data/fault_profiles/harsh.toml", _profile),
    "fault_profile_restart": ("ground_sim/data/fault_profiles/fsw_restart.toml", _profile),
    "replay_scenario": ("ground_sim/data/replay_default.toml", _replay),
    "sil_scenario": ("gnc/data/scenario_table2.toml", _sil_scenario),
    "fsw": ("flight_sw/data/fsw.toml", _fsw),
    "control": ("gnc/control/data/control.toml", _control),
    "gains": ("gnc/control/data/gains.toml", _gains),
}
DOCS = {k: ft.load(ROOT / rel) for k, (rel, _) in KINDS.items()}
PATHS = {k: [p for p in ft.leaf_paths(d)] for k, d in DOCS.items()}


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang("loader took longer than 20 s")


@pytest.fixture(scope="module", autouse=True)
def warm_plant():
    """Compile (or load) the plant kernels outside the per-file alarm (a cold cache takes tens of seconds)."""
    _fly_replay(ROOT / "ground_sim/data/replay_default.toml")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_params")


def _check_load(kind: str, path: Path, field_path: tuple | None):
    """Load ``path`` with the kind's loader: accepted, or ONE line of ConfigError naming the file (and field)."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(20)
    try:
        KINDS[kind][1](path)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg.strip(), f"multi-line error: {msg!r}"
        assert str(path) in msg, f"error does not name the file {path}: {msg!r}"
        if field_path is not None:
            names = [str(p) for p in field_path if isinstance(p, str)] + ["top-level", "bogus_field_xyz"]
            assert any(n in msg for n in names), f"error names no part of {field_path}: {msg!r}"
        return False
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return True


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_shipped_file_loads(kind):
    """The oracle's baseline: every shipped file is accepted as it is."""
    KINDS[kind][1](ROOT / KINDS[kind][0])


@pytest.mark.parametrize("kind", sorted(KINDS))
@FUZZ
@given(data=st.data())
def test_mutated_file_is_accepted_or_named(kind, data, workdir):
    doc = DOCS[kind]
    n = data.draw(st.integers(1, 2), label="mutations")
    applied = None
    for _ in range(n):
        paths = ft.leaf_paths(doc)
        if not paths:
            break
        p = data.draw(st.sampled_from(paths), label="field")
        m = data.draw(st.sampled_from(ft.KINDS), label="mutation")
        doc = ft.mutate(doc, p, m)
        applied = p if applied is None else None      # two mutations: the error may name either
    path = workdir / f"{kind}.toml"
    path.write_text(ft.dumps(doc))
    _check_load(kind, path, applied)


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("brk", ft.TEXT_BREAKS)
def test_broken_text_is_named(kind, brk, workdir):
    text = (ROOT / KINDS[kind][0]).read_text()
    path = workdir / f"{kind}_{brk}.toml"
    path.write_bytes(ft.break_text(text, brk))
    if brk == "top_extra" or (brk == "empty" and kind == "dispersions"):
        # a loader of one table refuses an unknown one; an empty dispersions file is a campaign of nominal
        # flights (every table optional): both may be accepted, never crash
        _check_load(kind, path, None)
    else:
        assert not _check_load(kind, path, None) or brk in ("truncate",), f"{brk} file accepted"


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_not_a_file_is_named(kind, workdir):
    for path in (workdir / "does_not_exist.toml", workdir):
        assert not _check_load(kind, path, None)


def _scalar_leaves(kind, types):
    doc = DOCS[kind]
    out = []
    for p in PATHS[kind]:
        v = ft._get(doc, p)
        if isinstance(v, types) and not isinstance(v, bool):
            out.append(p)
    return out


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_float_field_refuses_nan_and_a_table(kind, workdir):
    """Exhaustive over the shipped file's float fields (and arrays of floats): NaN and a table in place of the
    number are refused with the field named (the loaders check finiteness and types of every field)."""
    # gains.toml's [design] is the gain tool's record of how the table was made, not read by the loader
    def read(p):
        return not (kind == "gains" and p[0] == "design")
    floats = [p for p in _scalar_leaves(kind, float) if read(p)]
    arrays = [p for p in _scalar_leaves(kind, list) if read(p) and ft._get(DOCS[kind], p)
              and all(isinstance(x, float) for x in ft._get(DOCS[kind], p))]
    assert floats or arrays, f"{kind}: no float field found"
    path = workdir / f"{kind}_exhaustive.toml"
    for p, muts in [(p, ("nan", "type_table")) for p in floats] + [(p, ("list_nan", "type_table")) for p in arrays]:
        for m in muts:
            path.write_text(ft.dumps(ft.mutate(DOCS[kind], p, m)))
            assert not _check_load(kind, path, p), f"{kind}: {'.'.join(map(str, p))} = {m} accepted"
