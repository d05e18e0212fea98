"""granfit.sample: the posterior as numpy arrays and a dict ArviZ reads, the same as the CLI's
JSON for the same seed, and bad input as GranfitError."""

import json
import subprocess

import numpy as np
import pytest

import granfit
from conftest import PAPER

SMALL = dict(chains=2, draws=60, tune=60, seed=3)


@pytest.fixture(scope="module")
def posterior():
    return granfit.sample(PAPER / "steel-01.toml", **SMALL)


def test_draws_are_arrays_of_chains_by_draws(posterior):
    names = [p["name"] for p in posterior["parameters"]]
    assert names == ["alpha", "gamma"]
    for n in names:
        a = posterior["posterior"][n]
        assert isinstance(a, np.ndarray) and a.shape == (2, 60)
        assert np.all(np.isfinite(a))
    stats = posterior["sample_stats"]
    assert stats["diverging"].dtype == bool and stats["energy"].shape == (2, 60)
    p = posterior["parameters"][0]
    # The summary is of these draws.
    assert p["mean"] == pytest.approx(posterior["posterior"]["alpha"].mean(), rel=1e-12)
    assert p["q05"] <= p["q50"] <= p["q95"]


def test_the_same_seed_gives_the_cli_s_draws(posterior, cli, tmp_path):
    out = subprocess.run(
        [str(cli), "sample", str(PAPER / "steel-01.toml"), "--chains", "2", "--draws", "60",
         "--tune", "60", "--seed", "3", "--json"],
        capture_output=True, text=True, check=True,
    )
    doc = json.loads(out.stdout)
    for a, b in zip(doc["parameters"], posterior["parameters"]):
        assert a["name"] == b["name"]
        assert a["mean"] == b["mean"] and a["sd"] == b["sd"]


def test_arviz_reads_the_posterior(posterior):
    az = pytest.importorskip("arviz")
    idata = az.from_dict(posterior=posterior["posterior"], sample_stats=posterior["sample_stats"])
    s = az.summary(idata)
    assert list(s.index) == ["alpha", "gamma"]
    ours = {p["name"]: p for p in posterior["parameters"]}
    for name in ["alpha", "gamma"]:
        # ArviZ's rank-normalised split R-hat, bulk and tail ESS are the same estimators.
        assert float(az.rhat(idata)[name]) == pytest.approx(ours[name]["rhat"], rel=1e-6)
        assert float(az.ess(idata, method="bulk")[name]) == pytest.approx(
            ours[name]["ess_bulk"], rel=1e-6
        )
        assert float(az.ess(idata, method="tail")[name]) == pytest.approx(
            ours[name]["ess_tail"], rel=1e-6
        )
    assert int(idata.sample_stats["diverging"].sum()) == posterior["divergences"]
    assert np.allclose(az.bfmi(idata), [c["e_bfmi"] for c in posterior["per_chain"]], rtol=1e-9)


def test_bad_input_is_a_granfit_error():
    with pytest.raises(granfit.GranfitError, match="did you mean 'alpha'"):
        granfit.sample(PAPER / "steel-01.toml", prior="alpah=normal(1.8,0.1)", **SMALL)
    with pytest.raises(granfit.GranfitError, match="draws"):
        granfit.sample(PAPER / "steel-01.toml", chains=1, draws=0)
    with pytest.raises(granfit.GranfitError, match="pooled"):
        granfit.sample([PAPER / "steel-01.toml", PAPER / "steel-02.toml"], **SMALL)
