"""Timing of the Python layer against the Rust library (not a test).

    python python/bench.py [--runs 25]

Run from the repository root after `pip install ./python` (and, for the CLI row,
`cargo build --release`). Prints medians:
  * a fit of data/paper/steel-01 from Python (wall time of granfit.fit) vs the library's own
    time of the same fit (the report's `seconds`, measured inside Rust) and vs the CLI's
    `seconds` (`granfit fit --json`, the same library in its own process);
  * simulate on the 2800 × 8 recording of steel-01 (forward and with sensitivities): the wall
    time of granfit.simulate minus the library's simulation time (`stats["seconds"]`) — the
    Python call's overhead (argument conversion, numpy arrays out);
  * two experiments fitted by one Python thread vs two threads.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import threading
import sys
import time

# Not the source folder beside this script (it has no compiled extension): the installed
# package.
HERE = pathlib.Path(__file__).resolve().parent
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != HERE]

import granfit  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
PAPER = REPO / "data" / "paper"


def median_ms(xs):
    return 1e3 * statistics.median(xs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=25)
    n = ap.parse_args().runs
    exp = granfit.load(PAPER / "steel-01.toml")
    print(f"{exp!r}; {n} runs each, medians")

    granfit.fit(exp)  # warm-up
    wall, inner = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        r = granfit.fit(exp)
        wall.append(time.perf_counter() - t0)
        inner.append(r.seconds)
    print(f"fit steel-01 from Python: {median_ms(wall):.2f} ms; library's own time "
          f"{median_ms(inner):.2f} ms; ratio {statistics.median(wall) / statistics.median(inner):.3f}")

    binary = REPO / "target" / "release" / "granfit"
    if binary.is_file():
        cli = []
        for _ in range(n):
            out = subprocess.run([binary, "fit", PAPER / "steel-01.toml", "--json"],
                                 check=True, capture_output=True, text=True).stdout
            cli.append(json.loads(out)["experiments"][0]["seconds"])
        print(f"fit steel-01 by the CLI (its JSON seconds): {median_ms(cli):.2f} ms; "
              f"Python / CLI {statistics.median(wall) / statistics.median(cli):.3f}")
    else:
        print("(no target/release/granfit: cargo build --release for the CLI row)")

    for sens in (False, True):
        granfit.simulate(exp, 1.81, -5.58, sensitivities=sens)
        wall, inner = [], []
        for _ in range(n):
            t0 = time.perf_counter()
            s = granfit.simulate(exp, 1.81, -5.58, sensitivities=sens)
            wall.append(time.perf_counter() - t0)
            inner.append(s.stats["seconds"])
        over = [w - i for w, i in zip(wall, inner)]
        shape = "×".join(map(str, s.force.shape))
        print(f"simulate {shape}{' + sensitivities' if sens else ''}: {median_ms(wall):.3f} ms "
              f"from Python, {median_ms(inner):.3f} ms in Rust, overhead {median_ms(over):.3f} ms")

    exps = [exp, granfit.load(PAPER / "brass-03.toml")]

    def one():
        for e in exps:
            granfit.fit(e)

    def two():
        ts = [threading.Thread(target=granfit.fit, args=(e,)) for e in exps]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    t1, t2 = [], []
    for _ in range(max(5, n // 2)):
        for f, acc in ((one, t1), (two, t2)):
            t0 = time.perf_counter()
            f()
            acc.append(time.perf_counter() - t0)
    print(f"two fits (steel-01, brass-03): one thread {median_ms(t1):.1f} ms, two threads "
          f"{median_ms(t2):.1f} ms (ratio {statistics.median(t2) / statistics.median(t1):.2f})")


if __name__ == "__main__":
    main()
