"""One source of truth per control parameter: every dataclass default of gnc.control.params equals the shipped
control.toml (a default only serves a file that omits the field), and a disagreement is found by the check."""
import dataclasses

from gnc.config import defaults_disagreeing, read_toml
from gnc.control.params import Control, Terminal, control_path, load_control


def test_control_defaults_are_the_shipped_file():
    assert defaults_disagreeing(Control, read_toml(control_path())["control"]) == []


def test_a_file_that_omits_a_field_gets_the_shipped_value(tmp_path):
    raw = control_path().read_text()
    lines = [ln for ln in raw.splitlines() if not ln.startswith(("altitude_m =", "t_go_min_s ="))]
    f = tmp_path / "control.toml"
    f.write_text("\n".join(lines) + "\n")
    assert load_control(f).terminal == load_control().terminal


def test_the_check_finds_a_stale_default():
    @dataclasses.dataclass(frozen=True)
    class Stale(Terminal):
        altitude_m: float = 2000.0

    table = read_toml(control_path())["control"]["terminal"]
    assert defaults_disagreeing(Stale, table) == ["altitude_m: default 2000.0, file 1000.0"]
    assert defaults_disagreeing(Terminal, {k: v for k, v in table.items() if k != "enabled"}) == []
