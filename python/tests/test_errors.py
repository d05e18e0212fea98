"""Errors: GranfitError (a ValueError) with the file, line and key; TypeError for wrong types."""

import pytest

import granfit
from conftest import PAPER


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(granfit.GranfitError) as e:
        granfit.load(missing)
    assert "nope.toml" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(granfit.GranfitError, match="nope.toml"):
        granfit.fit(str(missing))
    with pytest.raises(granfit.GranfitError, match="nope"):
        granfit.load_dir(tmp_path / "nope")


def test_bad_key_names_file_line_and_key(tmp_path):
    m = tmp_path / "typo.toml"
    m.write_text('material = "steel"\nbeads = 70\nimpact_velocity_m_s = 1.5\nradius_m = 2.38\n')
    with pytest.raises(granfit.GranfitError) as e:
        granfit.load(m)
    msg = str(e.value)
    assert "typo.toml" in msg and "radius_m" in msg and "4" in msg
    assert "radius_mm" in msg  # did you mean


def test_bad_csv_names_line(tmp_path):
    (tmp_path / "x.csv").write_text("time_us,bead_9\n0,1\n0.2,abc\n")
    (tmp_path / "x.toml").write_text(
        'material = "steel"\nbeads = 70\nimpact_velocity_m_s = 1.5\ntraces = "x.csv"\n')
    with pytest.raises(granfit.GranfitError, match=r"x\.csv.*3"):
        granfit.load(tmp_path / "x.toml")


def test_bad_values_are_granfit_errors(steel01):
    with pytest.raises(granfit.GranfitError, match="alpha"):
        granfit.simulate(steel01, alpha=-1.0, gamma=-5.0)
    with pytest.raises(granfit.GranfitError, match="sensor bead 99"):
        granfit.simulate(steel01, 1.8, -5.5, sensors=[99])
    with pytest.raises(granfit.GranfitError, match="times must increase"):
        granfit.simulate(steel01, 1.8, -5.5, times_us=[0.0, 2.0, 1.0])
    with pytest.raises(granfit.GranfitError, match="solver"):
        granfit.fit(steel01, solver="newton")
    with pytest.raises(granfit.GranfitError, match="bounds"):
        granfit.fit(steel01, bounds=(1, 2))
    with pytest.raises(granfit.GranfitError, match="alpha0 and gamma0"):
        granfit.fit(steel01, alpha0=1.8)
    with pytest.raises(granfit.GranfitError, match="rtol"):
        granfit.fit(steel01, rtol=0.5)
    with pytest.raises(granfit.GranfitError, match="trigger_bound_us needs fit_trigger"):
        granfit.fit(steel01, trigger_bound_us=2)
    with pytest.raises(granfit.GranfitError, match="fix and free"):
        granfit.fit(steel01, fix=["velocity"], free="velocity")
    with pytest.raises(granfit.GranfitError, match="no recording"):
        granfit.simulate(granfit.Scene("steel", 10, impact_velocity_m_s=1.0), 1.8, -5.5)


def test_wrong_types_are_type_errors(steel01):
    with pytest.raises(TypeError):
        granfit.simulate(42, alpha=1.8, gamma=-5.5)
    with pytest.raises(TypeError):
        granfit.simulate(steel01, alpha="1.8", gamma=-5.5)
    with pytest.raises(TypeError):
        granfit.simulate(steel01, 1.8, -5.5, times_us="0,1,2")
    with pytest.raises(TypeError):
        granfit.fit(3.5)
    with pytest.raises(TypeError):
        granfit.fit(steel01, solver=3)
    with pytest.raises(TypeError):
        granfit.fit(steel01, window_us="100")
    with pytest.raises(TypeError, match="did you mean 'max_iterations'"):
        granfit.fit(steel01, max_iteration=3)
    with pytest.raises(TypeError):
        granfit.load(None)
    with pytest.raises(TypeError):
        granfit.Scene("steel", "seventy", impact_velocity_m_s=1.0)


def test_no_nan_leaves(steel01):
    r = granfit.fit(steel01, max_iterations=1)
    for name in ("alpha", "gamma", "alpha_std", "gamma_std", "correlation", "D"):
        v = getattr(r, name)
        assert v is None or v == v, name
