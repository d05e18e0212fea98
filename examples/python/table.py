"""Table I of the paper from the bundled (synthetic) recordings, with granfit and numpy only.

    python examples/python/table.py [data/paper]

Fits every experiment of the folder (in parallel: one call, the Rust thread pool), then per
material prints mean ± sd of the joint fits' α and γ over its experiments — the numbers of
`granfit table data/paper` (without the pooled fit, which `granfit.table` adds).
"""

import pathlib
import sys

import numpy as np

import granfit

folder = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "data/paper")
experiments = granfit.load_dir(folder)
results = granfit.fit(experiments)

print(f"{'material':<10} {'m (g)':>6} {'E (GPa)':>8} {'ν':>5} {'α ± sd':>20} {'γ ± sd':>20} {'n':>3}")
order = ["steel", "ptfe", "brass"]
materials = sorted({e.material for e in experiments},
                   key=lambda m: (order.index(m) if m in order else len(order), m))
for material in materials:
    rows = [(e, r) for e, r in zip(experiments, results) if e.material == material]
    alpha = np.array([r.alpha for _, r in rows])
    gamma = np.array([r.gamma for _, r in rows])
    props = rows[0][0].material_properties
    sd = lambda x: x.std(ddof=1) if x.size > 1 else float("nan")
    print(f"{material:<10} {props['mass_g']:>6g} {props['young_gpa']:>8g} {props['poisson']:>5g} "
          f"{alpha.mean():>11.4f} ± {sd(alpha):.4f} {gamma.mean():>11.4f} ± {sd(gamma):.4f} "
          f"{alpha.size:>3}")
