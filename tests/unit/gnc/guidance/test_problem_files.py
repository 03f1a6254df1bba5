"""GuidanceProblem.from_files refuses a scenario whose initial mass the vehicle cannot have (issue 16, item 3)."""
from pathlib import Path

import pytest

from gnc.config import ConfigError, data_path
from gnc.guidance.problem import GuidanceProblem


def _scenario_with_mass(tmp_path: Path, mass_kg: float) -> Path:
    text = data_path("scenario_table2.toml").read_text()
    assert "mass_kg = 14000.0" in text
    out = tmp_path / "scenario.toml"
    out.write_text(text.replace("mass_kg = 14000.0", f"mass_kg = {mass_kg!r}", 1))
    return out


@pytest.mark.parametrize("mass_kg", [14000.5, 1.0e6, 2750.0, 100.0])
def test_initial_mass_outside_dry_wet_names_the_file_and_field(tmp_path, mass_kg):
    path = _scenario_with_mass(tmp_path, mass_kg)
    with pytest.raises(ConfigError) as err:
        GuidanceProblem.from_files("SCVxTime1", nodes=10, scenario=path)
    assert str(path) in str(err.value) and "initial.mass_kg" in str(err.value)


@pytest.mark.parametrize("mass_kg", [14000.0, 12000.0, 2750.5])
def test_initial_mass_within_dry_wet_is_accepted(tmp_path, mass_kg):
    problem = GuidanceProblem.from_files("SCVxTime1", nodes=10, scenario=_scenario_with_mass(tmp_path, mass_kg))
    assert problem.scenario.initial.mass_kg == mass_kg
