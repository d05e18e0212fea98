"""Which dissipation law explains a recording? Synthesises one recording per law, then lets
`granfit.compare` rank the four laws on each (BIC, Akaike weights), and prints the profile
interval of the winning law's parameters beside their Wald interval.

    python examples/python/compare_laws.py [OUT_DIR]
"""

import pathlib
import sys
import tempfile

import granfit

TRUTH = {
    "laplacian": dict(alpha=1.74, gamma=-4.9),
    "contact": dict(alpha=1.5, gamma=-9.0),
    "dashpot": dict(gamma=-4.9),
    "kuwabara-kono": dict(tau_us=0.18),
}

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp())
paths = [granfit.synth(out, material="steel", velocity=1.55, law=law, name=law, force=True, **p)
         for law, p in TRUTH.items()]
c = granfit.compare(paths)
print(f"{'recording':<15} {'best (BIC)':<15} Akaike weights")
for e in c["experiments"]:
    w = ", ".join(f"{lf['law']} {lf['akaike_weight']:.2f}" for lf in e["laws"])
    print(f"{e['name']:<15} {e['best']:<15} {w}")
print(f"over the batch: {c['summary']['best']}")

# The paper's law on its own recording: profile and Wald 95 % intervals.
doc = granfit.profile(paths[0], law="laplacian", points=6)
for p in doc["parameters"]:
    lo, hi = p["interval_95"]
    print(f"{p['name']}: {p['estimate']:.4f}, profile [{lo:.4f}, {hi:.4f}], "
          f"Wald [{p['wald_95'][0]:.4f}, {p['wald_95'][1]:.4f}]")
