"""Campaigns from Python: granfit.synth(campaign=...) writes one, granfit.load gives its
shots (one by "campaign.toml#NAME"), and experiments pickle and fit the same after the trip."""

import pickle

import numpy as np

import granfit
from conftest import PAPER, synth_campaign


def test_a_campaign_loads_as_its_shots(tmp_path):
    path = synth_campaign(tmp_path)
    assert path.name == "run.toml"
    shots = granfit.load(path)
    assert [e.name for e in shots] == ["run-001", "run-002", "run-003", "run-004"]
    assert [e.impact_velocity_m_s for e in shots] == [1.0, 1.0, 1.4, 1.4]
    assert all(e.impact_velocity_sd_m_s == 0.02 for e in shots)
    assert [e.name for e in granfit.load_dir(path)] == [e.name for e in shots]
    one = granfit.load(f"{path}#run-003")
    assert one.name == "run-003"
    np.testing.assert_array_equal(one.forces, shots[2].forces)


def test_experiments_pickle_exactly(tmp_path):
    path = synth_campaign(tmp_path)
    for e in [granfit.load(PAPER / "steel-01.toml"), granfit.load(f"{path}#run-002")]:
        back = pickle.loads(pickle.dumps(e))
        assert (back.name, back.path, back.beads) == (e.name, e.path, e.beads)
        assert back.impact_velocity_m_s == e.impact_velocity_m_s
        np.testing.assert_array_equal(back.time_us, e.time_us)
        np.testing.assert_array_equal(back.forces, e.forces)
        assert granfit.fit(back).alpha == granfit.fit(e).alpha
