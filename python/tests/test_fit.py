"""granfit.fit: recovery of the truth, the CLI's JSON keys, lists, pooled fits, table."""

import json
import subprocess

import numpy as np
import pytest

import granfit
from conftest import PAPER


def test_fit_recovers_truth(steel01):
    truth = json.loads((PAPER / "steel-01.truth.json").read_text())
    r = granfit.fit(steel01)
    assert r.converged and r.status == "converged"
    assert r.alpha_std > 0 and r.gamma_std > 0
    assert abs(r.alpha - truth["alpha"]) < 3 * r.alpha_std
    assert abs(r.gamma - truth["gamma"]) < 3 * r.gamma_std
    assert -1 <= r.correlation <= 1
    assert r.impact_velocity_m_s == pytest.approx(1.77)
    assert r.impact_velocity_std_m_s is None  # held: the manifest states no sd
    assert set(r.gains) == set(int(b) for b in steel01.sensors)
    assert r.parameter_names[:2] == ["alpha", "gamma"]
    cov = r.covariance
    assert cov.shape == (2, 2) and np.sqrt(cov[0, 0]) == pytest.approx(r.alpha_std)
    d = r.to_dict()
    assert d["alpha"] == r.alpha and d["name"] == "steel-01"
    assert d["goodness_of_fit"]["explains"] is True
    assert r.goodness_of_fit == d["goodness_of_fit"] and r.budget == d["budget"]


def test_to_dict_keys_and_values_equal_the_cli_json(cli, steel01):
    out = subprocess.run([cli, "fit", PAPER / "steel-01.toml", "--json"], check=True,
                         capture_output=True, text=True).stdout
    ref = json.loads(out)["experiments"][0]
    d = granfit.fit(str(PAPER / "steel-01.toml")).to_dict()
    assert list(d) == list(ref)
    for k in ("alpha", "gamma", "alpha_std", "gamma_std", "iterations", "simulations"):
        assert d[k] == ref[k], k
    dp = granfit.fit(steel01, protocol="paper", fit_trigger=True).to_dict()
    out = subprocess.run([cli, "fit", PAPER / "steel-01.toml", "--json", "--protocol", "paper",
                          "--fit-trigger"], check=True, capture_output=True, text=True).stdout
    ref = json.loads(out)["experiments"][0]
    assert list(dp) == list(ref)
    assert dp["paper"]["alpha"] == ref["paper"]["alpha"]


def test_options_reach_the_settings(steel01):
    r = granfit.fit(steel01, sensors=[9, 24], solver="gn", alpha0=1.7, gamma0=-5.0,
                    bounds=(1, 2.5, -20, -0.1), window_us=120, weights=(1, 10), rtol=1e-6,
                    final_rtol=1e-7, max_iterations=20, covariance="white", baseline="none",
                    fit_trigger=True, trigger_bound_us=2, numerical_budget="never")
    assert r.sensors == [9, 24]
    assert r.trigger_offset_us is not None and abs(r.trigger_offset_us) <= 2
    assert r.to_dict()["start"] == [1.7, -5.0]
    assert "trigger_offset_std_us" in r.to_dict()


def test_nuisances_with_priors(tmp_path):
    path = granfit.synth(tmp_path, material="steel", velocity=1.55, alpha=1.74, gamma=-4.9,
                         velocity_error=0.02, velocity_sd_m_s=0.03, gain_sd=0.03,
                         gain_sd_stated=0.03, name="lab", seed=7)
    r = granfit.fit(path)
    assert r.impact_velocity_std_m_s is not None
    assert abs(r.impact_velocity_m_s - 1.55 * 1.02) < 3 * r.impact_velocity_std_m_s
    assert all(s is not None for s in r.gains_std.values())
    assert r.budget["alpha"]["velocity"] is not None
    fixed = granfit.fit(path, fix="velocity,gains")
    assert fixed.impact_velocity_std_m_s is None


def test_list_is_fitted_in_parallel_and_equals_single_fits():
    paths = [PAPER / "steel-01.toml", str(PAPER / "ptfe-01.toml")]
    rs = granfit.fit(paths)
    assert [r.name for r in rs] == ["steel-01", "ptfe-01"]
    for p, r in zip(paths, rs):
        one = granfit.fit(p)
        assert (one.alpha, one.gamma, one.alpha_std) == (r.alpha, r.gamma, r.alpha_std)


def test_pooled_fit_and_errors_return(tmp_path):
    exps = [granfit.load(PAPER / f"steel-0{i}.toml") for i in (1, 2)]
    pooled = granfit.fit(exps, pooled=True)
    assert pooled.name == "steel-01+steel-02"
    d = pooled.to_dict()
    assert d["n"] == 2 and len(d["nuisances"]) == 2
    with pytest.raises(granfit.GranfitError, match="one material"):
        granfit.fit([PAPER / "steel-01.toml", PAPER / "ptfe-01.toml"], pooled=True)
    rs = granfit.fit([PAPER / "steel-01.toml", tmp_path / "missing.toml"], errors="return")
    assert isinstance(rs[0], granfit.FitResult)
    assert isinstance(rs[1], granfit.GranfitError) and "missing.toml" in str(rs[1])


def test_table_as_the_cli(tmp_path, cli):
    files = [PAPER / f"steel-0{i}.toml" for i in (1, 2, 3)]
    t = granfit.table(files, csv=tmp_path / "t.csv")
    rows = t.rows
    assert [r["material"] for r in rows] == ["steel"] and rows[0]["n"] == 3
    assert "pooled" in rows[0]
    out = subprocess.run([cli, "table", *files, "--csv", tmp_path / "cli.csv"], check=True,
                         capture_output=True, text=True).stdout
    assert t.text.strip() in out
    assert (tmp_path / "t.csv").read_text() == (tmp_path / "cli.csv").read_text()
    means = np.mean([r.alpha for r in t.results])
    assert rows[0]["alpha_mean"] == pytest.approx(means, rel=1e-12)
