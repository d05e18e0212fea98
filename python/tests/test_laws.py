"""The dissipation laws from Python: simulate (sensitivities against finite differences),
fit (Kuwabara–Kono's τ recovered), compare (a dashpot recording attributed to the dashpot),
profile (intervals around the estimate), crystals through synth, and the errors of a bad law."""

import json
import subprocess

import numpy as np
import pytest

import granfit

# One parameter set per law, of the paper's dissipation strength (γ ≈ −5, τ = 0.18 µs).
LAWS = {
    "laplacian": dict(alpha=1.74, gamma=-4.9),
    "contact": dict(alpha=1.5, gamma=-4.9),
    "dashpot": dict(gamma=-4.9),
    "kuwabara-kono": dict(tau_us=0.18),
}
SCENE = dict(sensors=[5, 15], until_us=220, rtol=1e-13)
# Largest error of ∂F/∂θ relative to its peak (see test_sensitivities_match_finite_differences).
BOUND = {"laplacian": 1e-4, "contact": 1e-5, "dashpot": 1e-5, "kuwabara-kono": 1e-4}


def small_scene():
    return granfit.Scene("steel", 20, impact_velocity_m_s=1.2, wall=True)


@pytest.mark.parametrize("law", list(LAWS))
def test_sensitivities_match_finite_differences(law):
    """∂F/∂θ of every law against the 4-point central difference of rtol 1e-13 solves of
    ``simulate`` (steps 1e-3 of each parameter). The difference's truncation error is
    O(h⁴ F⁽⁵⁾) and its round-off ~ rtol·F/h ≈ 1e-10 of the peak, so what remains is the error
    of the sensitivities as ``simulate`` (and the fit) computes them: they ride along the
    state's steps, outside the error control. For ``contact`` and the dashpot that meets the
    library's 1e-5 target (measured 1.5e-6, 6.4e-7). Two laws get 1e-4 (BOUND), each for a
    documented reason (docs/model.md): the paper's law keeps its default freeze thresholds
    (test_simulate.py's bound; measured 1.6e-5), and Kuwabara–Kono's ∂f/∂δ ∝ δ^{−1/2} at each
    closing makes the sensitivities' local error ∝ h^{1/2}, which only the library's
    ``sensitivities_in_error_control`` brings under 1e-5 (measured here 4.4e-5)."""
    scene = small_scene()
    params = LAWS[law]
    s = granfit.simulate(scene, law=law, sensitivities=True, **params, **SCENE)
    assert s.law == law
    assert list(s.dforce_dtheta) == [k for k in ("alpha", "gamma", "tau_us") if k in params]
    assert s.params["law"] == law and all(s.params[k] == v for k, v in params.items())
    # dforce_dalpha / dforce_dgamma: the entries of dforce_dtheta, for the laws with them.
    for name, legacy in (("alpha", s.dforce_dalpha), ("gamma", s.dforce_dgamma)):
        if name in params:
            np.testing.assert_array_equal(legacy, s.dforce_dtheta[name])
        else:
            assert legacy is None
    for name, analytic in s.dforce_dtheta.items():
        h = 1e-3 * abs(params[name])

        def at(m):
            p = dict(params)
            p[name] += m * h
            return granfit.simulate(scene, law=law, **p, **SCENE).force

        numeric = (-at(2) + 8 * at(1) - 8 * at(-1) + at(-2)) / (12 * h)
        scale = np.abs(numeric).max()
        assert scale > 0, name
        err = np.abs(analytic - numeric).max() / scale
        assert err < BOUND[law], (law, name, err)


def test_laws_agree_where_they_coincide():
    """The dashpot is the paper's law and the contact law at α = 1 (docs/model.md, "Dissipation
    laws"): the same equations, so the same forces to the integrator's tolerance (rtol 1e-13:
    1e-9 of the peak leaves room for different floating-point orders)."""
    scene = small_scene()
    d = granfit.simulate(scene, law="dashpot", gamma=-4.9, **SCENE).force
    for law in ("laplacian", "contact"):
        f = granfit.simulate(scene, law=law, alpha=1.0, gamma=-4.9, **SCENE).force
        assert np.abs(f - d).max() <= 1e-9 * np.abs(d).max(), law
    # And the laws differ otherwise: α = 1.5 moves the forces by far more than that.
    c = granfit.simulate(scene, law="contact", alpha=1.5, gamma=-4.9, **SCENE).force
    assert np.abs(c - d).max() > 1e-3 * np.abs(d).max()


@pytest.fixture(scope="module")
def kk_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("kk")
    return granfit.synth(out, material="steel", velocity=1.55, law="kuwabara-kono", tau_us=0.18,
                         name="kk", seed=3)


def test_fit_recovers_kuwabara_kono_tau(kk_recording, cli):
    truth = json.loads(kk_recording.with_suffix(".truth.json").read_text())
    assert truth["law"] == "kuwabara-kono" and truth["tau_us"] == 0.18
    r = granfit.fit(kk_recording, law="kuwabara-kono")
    assert r.law == "kuwabara-kono" and r.converged
    assert r.tau_us_std is not None and r.tau_us_std > 0
    # A 1 % noise recording: the estimate within 3 sd of the truth.
    assert abs(r.tau_us - 0.18) < 3 * r.tau_us_std, (r.tau_us, r.tau_us_std)
    assert r.params == {"tau_us": r.tau_us, "tau_us_std": r.tau_us_std}
    assert r.alpha is None and r.gamma is None and r.alpha_std is None
    d = r.to_dict()
    assert d["law"] == "kuwabara-kono" and d["tau_us"] == r.tau_us and "alpha" not in d
    # The CLI's JSON for the same fit: the same keys in the same order, the same numbers.
    ref = json.loads(subprocess.run(
        [cli, "fit", kk_recording, "--law", "kuwabara-kono", "--json"], check=True,
        capture_output=True, text=True).stdout)["experiments"][0]
    assert list(d) == list(ref)
    assert (d["tau_us"], d["tau_us_std"]) == (ref["tau_us"], ref["tau_us_std"])
    # Options of the law: a start and bounds of τ reach the settings; from another start the
    # optimiser stops at the same optimum to its step tolerance (xtol_tau_rel = 1e-4 of τ;
    # measured 9e-5), a small fraction of the sd.
    r2 = granfit.fit(kk_recording, law="kuwabara-kono", tau0_us=0.1, tau_bounds_us=(0, 1))
    assert r2.to_dict()["start"] == [0.1]
    assert r2.tau_us == pytest.approx(r.tau_us, rel=3e-4)
    with pytest.raises(granfit.GranfitError, match="outside"):
        granfit.fit(kk_recording, law="kuwabara-kono", tau0_us=2.0, tau_bounds_us=(0, 1))


def test_dashpot_fit_params_and_table_refusal(tmp_path):
    path = granfit.synth(tmp_path, material="steel", velocity=1.55, law="dashpot", gamma=-4.9,
                         name="dp", seed=5)
    r = granfit.fit(path, law="dashpot")
    assert r.law == "dashpot" and r.alpha == 1.0 and r.alpha_std is None
    assert set(r.params) == {"gamma", "gamma_std"} and r.params["gamma"] == r.gamma
    assert abs(r.gamma + 4.9) < 3 * r.gamma_std
    assert r.tau_us is None
    # The dashpot starts from gamma0 alone; α is no start of it, nor of Kuwabara–Kono.
    started = granfit.fit(path, law="dashpot", gamma0=-3.0)
    assert started.to_dict()["start"] == [-3.0]
    assert started.gamma == pytest.approx(r.gamma, abs=0.05 * r.gamma_std)
    with pytest.raises(granfit.GranfitError, match="alpha0 is not a parameter of law dashpot"):
        granfit.fit(path, law="dashpot", alpha0=1.0, gamma0=-3.0)
    with pytest.raises(granfit.GranfitError, match="kuwabara-kono starts with tau0_us"):
        granfit.fit(path, law="kuwabara-kono", alpha0=1.0)
    with pytest.raises(granfit.GranfitError, match="alpha0 and gamma0 go together"):
        granfit.fit(path, law="contact", gamma0=-3.0)
    with pytest.raises(granfit.GranfitError, match="law dashpot has gamma"):
        granfit.table([path], law="dashpot")
    with pytest.raises(granfit.GranfitError, match="combine"):
        granfit.fit(path, law="kuwabara-kono", protocol="paper")


def test_compare_attributes_a_dashpot_recording_to_the_dashpot(tmp_path, cli):
    path = granfit.synth(tmp_path, material="steel", velocity=1.55, law="dashpot", gamma=-4.9,
                         name="dashpot", seed=11)
    c = granfit.compare(path)
    e = c["experiments"][0]
    assert e["name"] == "dashpot"
    assert [lf["law"] for lf in e["laws"]] == list(LAWS)
    assert e["best"] == "dashpot" and c["summary"]["best"] == "dashpot"
    w = {lf["law"]: lf["akaike_weight"] for lf in e["laws"]}
    assert w["dashpot"] == max(w.values()) and sum(w.values()) == pytest.approx(1.0)
    dp = next(lf for lf in e["laws"] if lf["law"] == "dashpot")
    assert set(dp["params"]) == {"gamma", "gamma_std"}
    assert abs(dp["params"]["gamma"] + 4.9) < 3 * dp["params"]["gamma_std"]
    # The CLI's `granfit compare --json` document, the same.
    ref = json.loads(subprocess.run([cli, "compare", path, "--json"], check=True,
                                    capture_output=True, text=True).stdout)
    assert list(c) == list(ref) and list(e) == list(ref["experiments"][0])
    for mine, theirs in zip(e["laws"], ref["experiments"][0]["laws"]):
        assert mine["law"] == theirs["law"]
        assert mine["bic"] == pytest.approx(theirs["bic"], rel=1e-12, abs=1e-9)
    two = granfit.compare([path], laws="dashpot,laplacian")
    assert [lf["law"] for lf in two["experiments"][0]["laws"]] == ["dashpot", "laplacian"]


def test_profile_intervals_bracket_the_estimate(steel01, cli):
    doc = granfit.profile(steel01, points=4)
    ref = json.loads(subprocess.run([cli, "profile", steel01.path, "--points", "4", "--json"],
                                    check=True, capture_output=True, text=True).stdout)
    assert list(doc) == list(ref)
    for mine, theirs in zip(doc["parameters"], ref["parameters"]):
        assert list(mine) == list(theirs)
        assert mine["interval_95"] == pytest.approx(theirs["interval_95"], rel=1e-12)
    assert doc["law"] == "laplacian" and doc["name"] == "steel-01"
    assert [p["name"] for p in doc["parameters"]] == ["alpha", "gamma"]
    for p in doc["parameters"]:
        lo, hi = p["interval_95"]
        wlo, whi = p["wald_95"]
        assert lo is not None and hi is not None, p["name"]
        assert lo < p["estimate"] < hi and wlo < p["estimate"] < whi
        # The profile's minimum is the estimate (each point a re-fit of the others).
        costs = [c for _, c in p["profile"]]
        assert min(costs) >= p["cost_at_estimate"] * (1 - 1e-6)
        assert len(p["profile"]) >= 9
    only = granfit.profile(steel01, params="gamma", points=2, width_sd=3.0)
    assert [p["name"] for p in only["parameters"]] == ["gamma"]


def test_profile_of_kuwabara_kono(kk_recording):
    doc = granfit.profile(kk_recording, law="kuwabara-kono", points=3, fit_trigger=True)
    (p,) = doc["parameters"]
    assert p["name"] == "tau_us"
    lo, hi = p["interval_95"]
    assert lo < p["estimate"] < hi


DIMER = """\
name = "dimer"
pattern = ["steel", "mybrass"]
beads = 20
impact_velocity_m_s = 0.9
precompression_n = 1.5

[materials.mybrass]
mass_g = 0.5
young_gpa = 100
poisson = 0.33

[striker]
material = "brass"
radius_mm = 3.0
"""


def test_synth_keeps_a_crystal_and_simulate_uses_it(tmp_path):
    scene = tmp_path / "dimer.toml"
    scene.write_text(DIMER)
    exp = granfit.load(scene)
    assert exp.crystal["precompression_n"] == 1.5
    assert [m["name"] for m in exp.crystal["pattern"]] == ["steel", "mybrass"]
    out = granfit.synth(tmp_path / "out", scene=scene, law="contact", alpha=1.5, gamma=-4.9,
                        sensors=[4, 12], noise=0.0, resolution_n=0.0, record_us=150,
                        name="dimer-syn")
    made = granfit.load(out)
    assert made.crystal == exp.crystal
    text = out.read_text()
    for key in ("pattern", "[materials.mybrass]", "[striker]", "precompression_n"):
        assert key in text, key
    # The recording is the crystal's simulation (noise and quantisation off): simulate reads
    # the same pattern, striker and static load (rtol 1e-10 in both).
    sim = granfit.simulate(made, law="contact", alpha=1.5, gamma=-4.9, rtol=1e-10)
    assert np.abs(sim.force - made.forces).max() <= 1e-9 * np.abs(made.forces).max()
    # The uniform chain of the same beads is another chain: its forces differ.
    uniform = granfit.Scene("steel", 20, impact_velocity_m_s=0.9)
    u = granfit.simulate(uniform, law="contact", alpha=1.5, gamma=-4.9, sensors=[4, 12],
                         times_us=made.time_us, rtol=1e-10)
    assert np.abs(u.force - made.forces).max() > 1e-2 * np.abs(made.forces).max()
    # Experiment.scene() keeps the crystal, and synth from it too.
    again = granfit.synth(tmp_path / "again", scene=made.scene(), alpha=1.5, gamma=-4.9,
                          law="contact", sensors=[4, 12], noise=0.0, resolution_n=0.0,
                          record_us=150, name="dimer-syn")
    assert granfit.load(again).crystal == exp.crystal
    np.testing.assert_array_equal(granfit.load(again).forces, made.forces)


def test_bad_laws_and_law_parameters_raise(steel01, tmp_path):
    E = granfit.GranfitError
    with pytest.raises(E, match="did you mean 'laplacian'"):
        granfit.simulate(steel01, 1.8, -5.5, law="laplacain")
    with pytest.raises(E, match="not a dissipation law"):
        granfit.fit(steel01, law="newton")
    with pytest.raises(E, match="did you mean 'dashpot'"):
        granfit.compare(steel01, laws=["laplacian", "dashpt"])
    with pytest.raises(E, match="not a dissipation law"):
        granfit.profile(steel01, law="viscous")
    with pytest.raises(E, match="not a dissipation law"):
        granfit.synth(tmp_path, material="steel", velocity=1.0, gamma=-5, law="linear")
    with pytest.raises(TypeError):
        granfit.simulate(steel01, 1.8, -5.5, law=3)
    # Each law's parameters exactly, as the CLI's --law checks them.
    with pytest.raises(E, match="alpha is not a parameter of law dashpot"):
        granfit.simulate(steel01, 1.0, -5.5, law="dashpot")
    with pytest.raises(E, match="law kuwabara-kono needs tau_us"):
        granfit.simulate(steel01, law="kuwabara-kono")
    with pytest.raises(E, match="tau_us is not a parameter of law laplacian"):
        granfit.simulate(steel01, 1.8, -5.5, tau_us=0.1)
    with pytest.raises(E, match="law laplacian needs gamma"):
        granfit.simulate(steel01, 1.8)
    with pytest.raises(E, match="tau_us = -1"):
        granfit.simulate(steel01, law="kuwabara-kono", tau_us=-1.0)
    with pytest.raises(E, match="tau0_us is a start of law kuwabara-kono"):
        granfit.fit(steel01, tau0_us=0.2)
    with pytest.raises(E, match="tau_bounds_us takes 2 numbers"):
        granfit.fit(steel01, law="kuwabara-kono", tau_bounds_us=(0, 1, 2))
    with pytest.raises(E, match="law laplacian has no parameter tau_us"):
        granfit.profile(steel01, params="tau_us")
    with pytest.raises(E, match="did you mean alpha"):
        granfit.profile(steel01, params=["alpah"])
    with pytest.raises(E, match="law= is for granfit.fit"):
        granfit.compare(steel01, law="dashpot")
    with pytest.raises(E, match="scan maps the"):
        granfit.scan(steel01, law="kuwabara-kono")
    with pytest.raises(E, match="law cannot be used with paper=True"):
        granfit.synth(tmp_path, paper=True, law="dashpot")
