"""The envelope grid: TOML loading, the designs, and the scenario of a point."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gnc import config
from gnc.config import ConfigError
from ground_sim.envelope.grid import DIMENSIONS, load_grid, point_scenario


def test_default_grid_is_a_latin_hypercube_with_the_nominal_point():
    g = load_grid()
    pts = g.points_table()
    assert len(pts) == g.points + 1
    nominal = point_scenario(config.load_scenario(), pts[0]).initial
    t2 = config.load_scenario().initial
    assert np.allclose(nominal.r_I_m, t2.r_I_m) and np.allclose(nominal.v_I_m_s, t2.v_I_m_s)
    assert nominal.mass_kg == t2.mass_kg
    u = g.unit_points()[1:]
    for j, name in enumerate(DIMENSIONS):        # one point in each of the n strata of every dimension
        strata = np.floor(u[:, j] * g.points).astype(int)
        assert sorted(strata) == list(range(g.points)), name
        lo, hi = getattr(g.ranges, name)
        vals = [p[name] for p in pts]
        assert lo <= min(vals) and max(vals) <= hi


def test_issue_ranges_are_covered():
    r = load_grid().ranges
    assert r.cross_range_m == (-3000.0, 3000.0) and r.speed_factor == (0.8, 1.2)
    assert r.flight_path_deg == (-10.0, 10.0) and r.mass_kg == (12000.0, 14000.0)


def test_factorial_design(tmp_path):
    f = tmp_path / "g.toml"
    f.write_text('[envelope]\ndesign = "factorial"\nlevels = 2\n')
    g = load_grid(f)
    pts = g.points_table()
    assert len(pts) == 2 ** len(DIMENSIONS)
    assert {p["cross_range_m"] for p in pts} == {-3000.0, 3000.0}


def test_point_scenario_moves_the_start_as_documented():
    base = config.load_scenario()
    p = dict(altitude_m=1000.0, downrange_m=2000.0, cross_range_m=-1500.0, speed_factor=0.9, flight_path_deg=5.0,
             mass_kg=12500.0)
    ini = point_scenario(base, p).initial
    r0, v0 = np.array(base.initial.r_I_m), np.array(base.initial.v_I_m_s)
    r, v = np.array(ini.r_I_m), np.array(ini.v_I_m_s)
    assert r[0] == pytest.approx(r0[0] + 1000.0)
    assert r[2] == pytest.approx(r0[2] - 2000.0)              # 2 km farther from the pad along the approach
    assert r[1] == pytest.approx(-1500.0)                     # cross-range is +y
    assert np.linalg.norm(v) == pytest.approx(0.9 * np.linalg.norm(v0))
    fpa = lambda w: math.degrees(math.atan2(w[0], np.linalg.norm(w[1:])))   # noqa: E731
    assert fpa(v) == pytest.approx(fpa(v0) + 5.0)
    assert np.allclose(v[1:] / np.linalg.norm(v[1:]), v0[1:] / np.linalg.norm(v0[1:]))   # heading kept
    assert ini.mass_kg == 12500.0


@pytest.mark.parametrize("text, field", [
    ('[envelope]\npoints = 0\n', "points"),
    ('[envelope]\ndesign = "sobol"\n', "design"),
    ('[envelope.ranges]\nspeed_factor = [1.2, 0.8]\n', "speed_factor"),
    ('[envelope]\nbogus = 1\n', "bogus"),
])
def test_bad_grid_file_names_the_field(tmp_path, text, field):
    f = tmp_path / "bad.toml"
    f.write_text(text if text.startswith("[envelope]") else "[envelope]\n" + text)
    with pytest.raises(ConfigError, match=field) as exc:
        load_grid(f)
    assert str(f) in str(exc.value)
