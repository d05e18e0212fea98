"""granfit.load, load_dir, Experiment attributes and synth."""

import numpy as np

import granfit
from conftest import PAPER


def test_experiment_attributes(steel01):
    e = steel01
    assert e.name == "steel-01" and e.material == "steel" and e.beads == 70
    assert e.wall is True and e.radius_mm == 2.38 and e.impact_velocity_m_s == 1.77
    assert e.impact_velocity_sd_m_s is None
    assert list(e.sensors) == [9, 16, 24, 31, 40, 50, 56, 63]
    t, f = e.time_us, e.forces
    assert f.shape == (t.size, 8) and f.dtype == np.float64
    raw = np.loadtxt(PAPER / "steel-01.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(raw[:, 0], t)
    np.testing.assert_array_equal(raw[:, 1:], f)
    assert e.material_properties["young_gpa"] == 193
    s = e.scene()
    assert s.beads == 70 and s.impact_velocity_m_s == 1.77
    assert "steel-01" in repr(e)


def test_load_dir():
    exps = granfit.load_dir(PAPER)
    assert len(exps) == 30
    assert exps[0].name == "brass-01" and exps[-1].name == "steel-10"
    both = granfit.load_dir([PAPER / "steel-01.toml", PAPER / "ptfe-02.toml"])
    assert [e.name for e in both] == ["steel-01", "ptfe-02"]


def test_synth_as_the_cli(tmp_path, cli):
    import subprocess

    kw = dict(material="ptfe", velocity=1.04, alpha=1.68, gamma=-1.56, name="p", seed=3,
              noise_rho=0.5, rc_us=800)
    path = granfit.synth(tmp_path / "py", **kw)
    subprocess.run([cli, "synth", tmp_path / "cli", "--material", "ptfe", "--velocity", "1.04",
                    "--alpha", "1.68", "--gamma", "-1.56", "--name", "p", "--seed", "3",
                    "--noise-rho", "0.5", "--rc-us", "800"], check=True, capture_output=True)
    for ext in ("toml", "csv"):
        assert (tmp_path / "py" / f"p.{ext}").read_text() == \
            (tmp_path / "cli" / f"p.{ext}").read_text()
    assert granfit.load(path).name == "p"
    try:
        granfit.synth(tmp_path / "py", **kw)
        raise AssertionError("overwrote")
    except granfit.GranfitError as e:
        assert "exists" in str(e)
    granfit.synth(tmp_path / "py", force=True, **kw)
    scene = granfit.Scene("brass", 30, impact_velocity_m_s=0.8)
    p2 = granfit.synth(tmp_path / "s", scene=scene, alpha=1.85, gamma=-6.84, sensors=[5, 20])
    e2 = granfit.load(p2)
    assert e2.beads == 30 and list(e2.sensors) == [5, 20] and e2.material == "brass"
