"""One assembly of the flight software (flight_sw/assembly.py): the overrides of fsw.toml, the aero-aware
default, the solver wrapping, and the same parameters for the same choices in SIL, the HIL node and the HIL
set-up."""
import dataclasses

import pytest

from flight_sw.assembly import FswChoices, build_flight_software, fsw_params, load_scenario_table
from flight_sw.hil.fsw_node import FswNodeConfig, node_choices
from flight_sw.params import load_fsw
from fsw_doubles import FakeClock, FakeGuidance
from gnc.config import ConfigError


def test_no_choice_is_the_file():
    base = load_fsw()
    p = fsw_params()
    assert p.scheduler == base.scheduler
    assert p.guidance == dataclasses.replace(base.guidance, aero_aware=False)   # plant "drag": Eq. 31 off


def test_overrides_reach_their_fields():
    p = fsw_params(FswChoices(case="SCVxTime1", rate_hz=50.0, guidance_budget_s=2.5, guidance_latency_s=4.0))
    assert (p.scheduler.base_rate_hz, p.scheduler.control_rate_hz) == (50.0, 50.0)
    assert p.scheduler.guidance_budget_s == 2.5 and p.guidance.worst_case_latency_s == 4.0
    assert p.guidance.case == "SCVxTime1"
    det = fsw_params(FswChoices(params=load_fsw().deterministic()))
    assert det.guidance.budget_mode == "iterations"


@pytest.mark.parametrize("plant_aero, choice, expected", [("drag", None, False), ("tables", None, True),
                                                          ("tables", False, False), ("drag", True, True)])
def test_aero_aware_default_follows_the_plant_model(plant_aero, choice, expected):
    assert fsw_params(FswChoices(plant_aero=plant_aero, aero_aware=choice)).guidance.aero_aware is expected


def test_a_bad_override_is_refused():
    with pytest.raises((ValueError, ConfigError)):
        fsw_params(FswChoices(rate_hz=-5.0))


def test_build_wraps_the_given_solver_and_wires_the_flight_software():
    clk = FakeClock()
    g = FakeGuidance(clk)
    seen = []

    def wrap(solver):
        seen.append(solver)
        return solver

    f = build_flight_software(FswChoices(rate_hz=50.0), solver=g, clock=clk, wrap_solver=wrap)
    # the flight software flies it inside the engine's mode sequence (flight_sw.engine_plan)
    assert seen == [g] and f.solver.inner is g and f.worker.solver is f.solver
    assert f.params.scheduler.base_rate_hz == 50.0 and f.tick_s == pytest.approx(0.02)
    assert not f.started


def test_sil_and_the_hil_node_get_the_same_flight_software_parameters(tmp_path):
    from ground_sim.hil.setup import SimChoices, sil_config
    ch = SimChoices(case="SCVxTime1", aero="tables", rate_hz=50.0, guidance_budget_s=3.0, guidance_latency_s=5.0)
    sil = sil_config(ch)
    sil_params = fsw_params(FswChoices(case=sil.case, plant_aero=sil.aero, aero_aware=sil.aero_aware,
                                       rate_hz=sil.control_rate_hz, params=sil.fsw))
    node = node_choices(FswNodeConfig(case="SCVxTime1", aero="tables", rate_hz=50.0, guidance_budget_s=3.0,
                                      guidance_latency_s=5.0))
    assert fsw_params(node) == sil_params


def test_scenario_table_names_the_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[other]\nx = 1\n")
    with pytest.raises(ConfigError, match=r"s\.toml: missing top-level table \[scenario\]"):
        load_scenario_table(f)
    assert load_scenario_table(None) is not None


def test_flight_guidance_is_built_without_the_aoa_continuation_unless_asked():
    from flight_sw.assembly import build_guidance
    from gnc import config
    assert load_fsw().guidance.aoa_continuation is False            # the shipped flight setting
    shipped = config.load_guidance().stc_continuation_ratio
    assert shipped > 0                                              # ... although the guidance file has it on
    pr, _ = build_guidance("SCVxTime1", 5, False)
    assert pr.settings.stc_continuation_ratio == 0.0
    pr, _ = build_guidance("SCVxTime1", 5, False, aoa_continuation=True)
    assert pr.settings.stc_continuation_ratio == shipped
    clk = FakeClock()
    fsw = build_flight_software(solver=FakeGuidance(clk), clock=clk)
    assert fsw._same_problem_guidance("LosslessTime1", 5).problem.settings.stc_continuation_ratio == 0.0
