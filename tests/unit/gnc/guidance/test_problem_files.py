"""GuidanceProblem.from_files refuses a scenario whose initial mass the vehicle cannot have (issue 16, item 3), and
the shipped Szmuk & Acikmese 2018 files state the problem of the public reference (issue 12)."""
from pathlib import Path

import numpy as np
import pytest
import szmuk_oracle as ea

from gnc.config import ConfigError, data_path
from gnc.guidance.problem import GuidanceProblem
from gnc.models.dynamics import NX, dynamics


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


# ------------------------------------------------------------- the shipped Szmuk & Acikmese 2018 problem (issue 12)
ND = data_path("problems/szmuk2018")


@pytest.fixture(scope="module")
def szmuk():
    return GuidanceProblem.from_files("SCVxTime1", nodes=50, vehicle=ND / "vehicle.toml",
                                      environment=ND / "environment.toml", scenario=ND / "scenario.toml")


def test_szmuk_files_state_the_reference_dynamics(szmuk):
    """gnc's Eq. 1 with the shipped files equals EmbersArc's right-hand side (szmuk_oracle, written from its
    model_6dof.py) at random states and thrusts: mass flow, gravity, thrust arm, inertia, vacuum."""
    rng = np.random.default_rng(12)
    f = np.empty(NX)
    for _ in range(20):
        x = np.r_[rng.uniform(1.0, 2.0), rng.normal(size=6) * 3.0, rng.normal(size=4), rng.normal(size=3)]
        x[7:11] /= np.linalg.norm(x[7:11])
        u = rng.normal(size=3) * 2.0
        dynamics(x, u, szmuk.vehicle.aero.c_ax, szmuk.params, f)
        f_ea = ea.f(ea.from_gnc(x[None, :])[0], u)
        np.testing.assert_allclose(ea.from_gnc(f[None, :])[0], f_ea, rtol=1e-6, atol=1e-5)


def test_szmuk_files_state_the_reference_boundary_conditions_and_limits(szmuk):
    x0, q0_fixed = szmuk.initial_state()
    assert not q0_fixed                                   # EmbersArc: the initial attitude is free
    np.testing.assert_array_equal(ea.from_gnc(x0[None, :])[0, np.r_[0:7, 11:14]], ea.X_INIT[np.r_[0:7, 11:14]])
    np.testing.assert_array_equal(ea.from_gnc(szmuk.final_state()[None, :])[0, 1:], ea.X_FINAL[1:])
    v, s = szmuk.vehicle, szmuk.scenario
    assert (v.mass.wet_mass_kg, v.mass.dry_mass_kg) == (ea.M_WET, ea.M_DRY)
    assert (v.engine.thrust_min_n, v.engine.thrust_max_n) == (ea.T_MIN, ea.T_MAX)
    assert np.tan(np.radians(v.engine.gimbal_max_deg)) == pytest.approx(ea.TAN_DELTA_MAX)
    assert np.tan(np.radians(s.glide_slope_deg)) == pytest.approx(ea.TAN_GAMMA_GS)
    assert szmuk.consts.tilt_cone == pytest.approx(ea.TILT_CONE)
    assert np.radians(v.limits.omega_max_deg_s) == pytest.approx(ea.W_MAX)
    assert s.final_thrust_axial                           # EmbersArc: U[1:3, K-1] = 0
    assert s.tof_guess_s == 3.0
