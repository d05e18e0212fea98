"""granfit: fit the dissipation law (the paper's (alpha, gamma), or contact, dashpot,
Kuwabara–Kono) of the dissipative Hertzian chain to
force recordings of solitary waves in granular chains.

A thin layer over the Rust library (numpy in and out)::

    import granfit
    exp = granfit.load("data/paper/steel-01.toml")
    sim = granfit.simulate(exp, alpha=1.81, gamma=-5.58, sensitivities=True)
    r = granfit.fit(exp)
    print(r.alpha, r.alpha_std, r.to_dict()["goodness_of_fit"]["verdict"])
    s = granfit.scan(exp, alpha="1.6:2.0:5", gamma=(-7.0, -4.5, 5))  # the paper's D/Δ maps
    granfit.plot(exp, "plots-steel-01")  # the paper's validation figures
    c = granfit.compare(exp)  # every law fitted and ranked by BIC (`granfit compare --json`)
    p = granfit.profile(exp, params="alpha")  # profile likelihood (`granfit profile --json`)
    k = granfit.fit(exp, law="kuwabara-kono")  # another law: k.law, k.params, k.tau_us

Every library error raises ``granfit.GranfitError`` (a ``ValueError``) with the library's
message (file, line, key); the GIL is released while simulating and fitting.
"""

from ._granfit import (
    Experiment,
    FitResult,
    GranfitError,
    ScanResult,
    Scene,
    Simulation,
    Table,
    __version__,
    compare,
    fit,
    load,
    load_dir,
    plot,
    profile,
    scan,
    simulate,
    synth,
    table,
)

__all__ = [
    "Experiment",
    "FitResult",
    "GranfitError",
    "ScanResult",
    "Scene",
    "Simulation",
    "Table",
    "__version__",
    "compare",
    "fit",
    "load",
    "load_dir",
    "plot",
    "profile",
    "scan",
    "simulate",
    "synth",
    "table",
]
