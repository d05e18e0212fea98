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

    # The GIL is released during a fit: a Python counter keeps running in this thread while
    # another thread fits. Its rate during the fits against its rate alone is ~1 with the GIL
    # released (or 0.5 on a machine with one free core) and ~0 with it held (only the fit's few
    # Python statements would let it run): no timing of the fit itself, so a loaded machine
    # slows both rates alike.
    def count_for(seconds, stop=None):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds and not (stop and stop.is_set()):
            n += 1
        return n, time.perf_counter() - t0

    alone, dt_alone = count_for(0.2)
    done = threading.Event()

    def fits():
        for _ in range(5):
            for e in exps:
                granfit.fit(e)
        done.set()

    t = threading.Thread(target=fits)
    t.start()
    during, dt_during = count_for(60.0, done)
    t.join()
    ratio = (during / dt_during) / (alone / dt_alone)
    print(f"\ncounter rate during the fits / alone: {ratio:.2f}")
    assert ratio > 0.1
