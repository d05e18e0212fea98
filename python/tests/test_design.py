"""granfit.design: the prediction a fit would report, as `granfit design --json`."""


import pytest

import granfit


def test_design_returns_the_cli_document(steel01):
    d = granfit.design(steel01, alpha=1.74, gamma=-4.9)
    names = [p["name"] for p in d["parameters"]]
    assert names[:2] == ["alpha", "gamma"]
    sd = {p["name"]: p["predicted_std"] for p in d["parameters"]}
    assert 0 < sd["alpha"] < 0.1 and 0 < sd["gamma"] < 0.1
    assert d["design"]["sensors"] == [9, 16, 24, 31, 40, 50, 56, 63]
    assert len(d["correlation"]) == 2
    assert d["identifiability"]["eigenvalues"][0] <= d["identifiability"]["eigenvalues"][-1]


def test_design_chooses_sensors_and_plans_a_campaign(steel01):
    d = granfit.design(steel01, alpha=1.74, gamma=-4.9, choose_sensors=2,
                       candidates=[9, 24, 40, 63])
    assert len(d["choice"]["chosen"]) == 2
    assert d["design"]["sensors"] == d["choice"]["chosen"]
    c = granfit.design(steel01, velocities=[1.77, 1.04], fit_trigger=True)
    assert [v["velocity"] for v in c["per_velocity"]] == [1.77, 1.04]
    pooled = c["parameters"][0]["predicted_std"]
    assert all(pooled < v["parameters"][0]["predicted_std"] for v in c["per_velocity"])


def test_design_rejects_bad_options(steel01):
    with pytest.raises(granfit.GranfitError, match="noise_rho"):
        granfit.design(steel01, noise_rho=1.5)
    with pytest.raises(granfit.GranfitError, match="target"):
        granfit.design(steel01, target="beta")
    with pytest.raises(TypeError):
        granfit.design([steel01, steel01])
