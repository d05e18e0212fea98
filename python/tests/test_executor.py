"""Fits spread over processes: FitResult pickles exactly, and ``executor=`` (a process pool, a
Dask cluster) gives the serial results to the last digit."""

import concurrent.futures
import multiprocessing
import pickle

import numpy as np
import pytest

import granfit
from conftest import synth_campaign


def campaign(tmp_path, velocities, repeats):
    return synth_campaign(
        tmp_path, velocities, repeats, gain_sd=0.02, gain_sd_stated=0.02
    )


def strip(doc):
    """A document without its wall times ("seconds", which differ between any two runs)."""
    if isinstance(doc, dict):
        return {k: strip(v) for k, v in doc.items() if k != "seconds"}
    if isinstance(doc, list):
        return [strip(v) for v in doc]
    return doc


def same(a, b):
    """Two fits are the same: every number of their documents and covariances, exactly (but
    the wall time, which differs between any two runs)."""
    da, db = a.to_dict(), b.to_dict()
    da.pop("seconds"), db.pop("seconds")
    assert da == db
    np.testing.assert_array_equal(a.covariance, b.covariance)
    assert (a.alpha, a.gamma, a.alpha_std, a.gamma_std) == (b.alpha, b.gamma, b.alpha_std, b.gamma_std)


def test_fit_results_pickle_exactly(tmp_path):
    path = campaign(tmp_path, [1.2], 1)
    r = granfit.fit(granfit.load(f"{path}#run-001"), fit_trigger=True)
    back = pickle.loads(pickle.dumps(r))
    same(back, r)
    assert back.path == r.path and back.gains == r.gains


def test_a_process_pool_fits_like_the_serial_fit(tmp_path):
    path = campaign(tmp_path, [1.0, 1.5], 2)
    serial = granfit.fit(path, fit_trigger=True)
    # "spawn": a forked child of a process that has run granfit would not have its threads.
    spawn = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=spawn) as pool:
        spread = granfit.fit(path, fit_trigger=True, executor=pool)
        compared = granfit.compare(path, laws="laplacian,contact", executor=pool)
        profiled = granfit.profile(f"{path}#run-002", params="alpha", points=4, executor=pool)
    assert len(spread) == len(serial) == 4
    for a, b in zip(spread, serial):
        same(a, b)
    assert strip(compared) == strip(granfit.compare(path, laws="laplacian,contact"))
    assert strip(profiled) == strip(granfit.profile(f"{path}#run-002", params="alpha", points=4))
    with pytest.raises(granfit.GranfitError, match="pooled=True needs them together"):
        granfit.fit(path, pooled=True, executor=pool)


def test_a_dask_cluster_fits_a_campaign(tmp_path):
    distributed = pytest.importorskip("distributed")
    path = campaign(tmp_path, [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9], 2)
    serial = granfit.fit(path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        spread = granfit.fit(path, executor=client.get_executor())
    assert len(spread) == len(serial) == 20
    for a, b in zip(spread, serial):
        same(a, b)
