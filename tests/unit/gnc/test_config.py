"""Parameter files load into validated frozen dataclasses; bad fields are named in the error."""
import dataclasses
from pathlib import Path

import pytest

from gnc import config
from gnc.config import ConfigError


def test_shipped_files_load():
    v = config.load_vehicle()
    assert v.mass.wet_mass_kg == 14000.0 and v.mass.dry_mass_kg == 2750.0
    assert v.engine.thrust_max_n == 600e3 and v.engine.gimbal_max_deg == 10.0
    assert config.load_scenario().initial.r_I_m == (25000.0, 0.0, -15000.0)
    assert config.load_guidance().nodes >= 3
    assert config.load_environment().atmosphere == "us76"
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.name = "x"


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "f.toml"
    p.write_text(text)
    return p


def _vehicle_text(**replace):
    text = config.data_path("vehicle.toml").read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize("old,new,field", [
    ("isp_s = 300.0", "isp_s = -3.0", "isp_s"),
    ("isp_s = 300.0", "isp_s = \"fast\"", "vehicle.engine.isp_s"),
    ("isp_s = 300.0", "", "vehicle.engine.isp_s: missing"),
    ("isp_s = 300.0", "isp_s = 300.0\nispp = 1.0", "ispp"),
    ("wet_mass_kg = 14000.0", "wet_mass_kg = 2000.0", "wet_mass_kg"),
    ("gimbal_max_deg = 10.0", "gimbal_max_deg = 95.0", "gimbal_max_deg"),
    ("thrust_vac_min_n = 65066.25", "thrust_vac_min_n = 7.0e5", "thrust_vac_min_n"),
    ("thrust_vac_min_n = 65066.25", "thrust_vac_min_n = -1.0", "thrust_vac_min_n"),
])
def test_bad_vehicle_fields_are_named(tmp_path, old, new, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        config.load_vehicle(_write(tmp_path, _vehicle_text(**{old: new})))


def test_bad_environment_and_guidance(tmp_path):
    with pytest.raises(ConfigError, match="atmosphere"):
        config.load_environment(_write(tmp_path, '[environment]\natmosphere = "mars"\n'))
    text = config.data_path("guidance.toml").read_text().replace("nodes = 30", "nodes = 2")
    with pytest.raises(ConfigError, match="nodes"):
        config.load_guidance(_write(tmp_path, text))
    with pytest.raises(ConfigError, match="not found"):
        config.load_guidance(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        config.load_guidance(_write(tmp_path, "[guidance\n"))


def test_environment_variants_for_other_problems(tmp_path):
    env = config.load_environment(_write(tmp_path, '[environment]\natmosphere = "none"\ngravity = "constant"\n'
                                                   'back_pressure = false\ng0_m_s2 = 1.0\n'))
    assert env.atmosphere_code == 0 and env.gravity == "constant" and env.g0_m_s2 == 1.0
