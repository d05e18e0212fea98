"""granfit.simulate against the Rust CLI's output and against finite differences."""

import csv
import io
import subprocess

import numpy as np
import pytest

import granfit
from conftest import PAPER, REPO


def read_cli_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    return header, data


def test_simulate_experiment_matches_cli(cli, steel01):
    out = subprocess.run(
        [cli, "simulate", PAPER / "steel-01.toml", "--alpha", "1.81", "--gamma", "-5.58",
         "--sensitivities"],
        check=True, capture_output=True, text=True,
    ).stdout
    header, ref = read_cli_csv(out)
    sim = granfit.simulate(steel01, alpha=1.81, gamma=-5.58, sensitivities=True,
                           velocity_sensitivity=True)
    n = len(steel01.sensors)
    assert sim.force.shape == (len(steel01.time_us), n) == (ref.shape[0], n)
    assert header[1:1 + n] == [f"bead_{b}" for b in sim.sensors]
    np.testing.assert_array_equal(sim.sensors, steel01.sensors)
    np.testing.assert_allclose(sim.time_us, ref[:, 0], rtol=0, atol=1e-9)
    peak = np.abs(ref[:, 1:1 + n]).max()
    for k, arr in enumerate([sim.force, sim.dforce_dalpha, sim.dforce_dgamma,
                             sim.dforce_dvelocity]):
        block = ref[:, 1 + k * n:1 + (k + 1) * n]
        scale = max(np.abs(block).max(), 1e-300)
        assert np.abs(arr - block).max() <= 1e-9 * scale, k
    assert sim.force.max() == pytest.approx(peak, rel=1e-9)
    assert sim.force.flags["C_CONTIGUOUS"]
    assert sim.stats["seconds"] > 0


def test_simulate_scene_grid_matches_cli(cli):
    out = subprocess.run(
        [cli, "simulate", REPO / "data" / "scenes" / "steel-70.toml", "--alpha", "1.74",
         "--gamma", "-4.9", "--sensors", "9,63", "--until-us", "560", "--rc-us", "1000"],
        check=True, capture_output=True, text=True,
    ).stdout
    _, ref = read_cli_csv(out)
    scene = granfit.Scene(material="steel", beads=70, impact_velocity_m_s=1.77, wall=True)
    sim = granfit.simulate(scene, alpha=1.74, gamma=-4.9, sensors=[9, 63],
                           times_us=np.arange(0, 2801) * 0.2, rc_us=1000)
    assert sim.force.shape == (2801, 2)
    assert sim.dforce_dalpha is None and sim.dforce_dvelocity is None
    np.testing.assert_allclose(sim.force, ref[:, 1:], rtol=0, atol=1e-9 * ref[:, 1:].max())
    grid = granfit.simulate(scene, 1.74, -4.9, sensors=[9, 63], until_us=560, rc_us=1000)
    np.testing.assert_allclose(grid.time_us, ref[:, 0], atol=1e-12)


def test_sensitivities_match_finite_differences():
    """∂F/∂α, ∂F/∂γ, ∂F/∂v against the 4-point central difference of rtol 1e-13 solves (as
    tests/simulator.rs; h = 2e-3, 2e-3 |γ|, 3e-4 v). The bound 1e-4 of the largest derivative
    leaves room for the default skipping's freeze decisions, which the Rust test turns off
    (measured here: 2.3e-5, 3.5e-6, 4.0e-7)."""
    scene = granfit.Scene("steel", 20, impact_velocity_m_s=1.2, wall=True)
    a, g, v = 1.74, -4.9, 1.2
    kw = dict(sensors=[5, 15], until_us=220, rtol=1e-13)
    s = granfit.simulate(scene, a, g, sensitivities=True, velocity_sensitivity=True, **kw)
    assert s.dforce_dvelocity.shape == s.force.shape == (1101, 2)

    def force(d):
        return granfit.simulate(scene, d["alpha"], d["gamma"], velocity=d["velocity"],
                                **kw).force

    for name, analytic, h in [("alpha", s.dforce_dalpha, 2e-3),
                              ("gamma", s.dforce_dgamma, 2e-3 * abs(g)),
                              ("velocity", s.dforce_dvelocity, 3e-4 * v)]:
        def at(m):
            d = dict(alpha=a, gamma=g, velocity=v)
            d[name] += m * h
            return force(d)

        numeric = (-at(2) + 8 * at(1) - 8 * at(-1) + at(-2)) / (12 * h)
        err = np.abs(analytic - numeric).max() / np.abs(numeric).max()
        assert err < 1e-4, (name, err)


def test_scene_custom_material_and_overrides():
    custom = granfit.Scene("glass", 10, impact_velocity_m_s=1.0, mass_g=0.14, young_gpa=63,
                           poisson=0.2)
    assert custom.material == "glass"
    assert custom.material_properties["young_gpa"] == 63
    heavy = granfit.Scene("steel", 10, impact_velocity_m_s=1.0, mass_g=0.9)
    assert heavy.material_properties["mass_g"] == 0.9
    assert heavy.material_properties["poisson"] == 0.3
    with pytest.raises(granfit.GranfitError, match="unknown material preset 'wood'"):
        granfit.Scene("wood", 10, impact_velocity_m_s=1.0)
    with pytest.raises(granfit.GranfitError, match="poisson"):
        granfit.Scene("steel", 10, impact_velocity_m_s=1.0, poisson=0.7)
    with pytest.raises(granfit.GranfitError, match="impact velocity"):
        granfit.Scene("steel", 10, impact_velocity_m_s=-1.0)
