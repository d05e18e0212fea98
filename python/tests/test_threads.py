"""The GIL is released while fitting: two Python threads fit two experiments side by side."""

import os
import threading
import time

import pytest

import granfit
from conftest import PAPER


def key(r):
    d = r.to_dict()
    d.pop("seconds")
    return d


def test_two_threads_fit_side_by_side():
    exps = [granfit.load(PAPER / "steel-01.toml"), granfit.load(PAPER / "brass-03.toml")]
    sequential = [granfit.fit(e) for e in exps]

    def one_thread():
        return [granfit.fit(e) for e in exps]

    def two_threads():
        out = [None, None]

        def work(i):
            out[i] = granfit.fit(exps[i])

        ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        return out

    results = two_threads()
    assert [key(r) for r in results] == [key(r) for r in sequential]

    # Interleaved rounds, best of each: a transient load on the machine hits both alike.
    t1 = t2 = float("inf")
    for _ in range(9):
        for f, which in ((one_thread, 1), (two_threads, 2)):
            t0 = time.perf_counter()
            f()
            dt = time.perf_counter() - t0
            if which == 1:
                t1 = min(t1, dt)
            else:
                t2 = min(t2, dt)
    print(f"\none thread fitting both: {t1 * 1e3:.1f} ms; two threads: {t2 * 1e3:.1f} ms "
          f"(ratio {t2 / t1:.2f})")
    if (os.cpu_count() or 1) < 2:
        pytest.skip("fewer than 2 cores: the threads cannot run side by side")
    assert t2 < 0.85 * t1
