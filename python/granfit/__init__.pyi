"""Type stubs of granfit (the Rust extension granfit._granfit)."""

import os
import pathlib
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
LawName = Literal["laplacian", "contact", "dashpot", "kuwabara-kono"]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

class GranfitError(ValueError):
    """Every error granfit reports (a file that does not load — the message names the file,
    line, column and key —, a bad value, a failed simulation or fit)."""

class Experiment:
    """One experiment: a manifest and its recordings (read-only)."""
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> pathlib.Path: ...
    @property
    def traces_path(self) -> Optional[pathlib.Path]: ...
    @property
    def material(self) -> str: ...
    @property
    def material_properties(self) -> Dict[str, Any]: ...
    @property
    def beads(self) -> int: ...
    @property
    def radius_mm(self) -> float: ...
    @property
    def wall(self) -> bool: ...
    @property
    def impact_velocity_m_s(self) -> float: ...
    @property
    def impact_velocity_sd_m_s(self) -> Optional[float]: ...
    @property
    def sensors(self) -> IntArray:
        """The sensor bead of each recorded column."""
    @property
    def time_us(self) -> FloatArray:
        """Sample times (µs), 1-D."""
    @property
    def forces(self) -> FloatArray:
        """Recorded forces (N), samples × sensors."""
    @property
    def crystal(self) -> Dict[str, Any]:
        """What the manifest adds for any crystal: pattern, striker, wall_contact,
        precompression_n, tilt_deg, as far as it states them ({} for a uniform chain)."""
    def scene(self) -> Scene:
        """The chain as a Scene (a crystal's pattern, striker, wall and static load kept)."""

class Scene:
    """A uniform chain: ``beads`` identical beads struck by one more of them."""
    def __init__(
        self,
        material: str = "steel",
        beads: int = 70,
        *,
        impact_velocity_m_s: float,
        wall: bool = True,
        radius_mm: float = 2.38,
        mass_g: Optional[float] = None,
        young_gpa: Optional[float] = None,
        poisson: Optional[float] = None,
    ) -> None: ...
    @property
    def material(self) -> str: ...
    @property
    def material_properties(self) -> Dict[str, Any]: ...
    @property
    def beads(self) -> int: ...
    @property
    def radius_mm(self) -> float: ...
    @property
    def wall(self) -> bool: ...
    @property
    def impact_velocity_m_s(self) -> float: ...
    @property
    def crystal(self) -> Dict[str, Any]:
        """The crystal's keys, as ``Experiment.crystal`` ({} for a uniform chain)."""

class Simulation:
    """Sensor forces (times × sensors) and, when asked for, their derivatives."""
    @property
    def law(self) -> LawName:
        """The dissipation law simulated."""
    @property
    def dforce_dtheta(self) -> Optional[Dict[str, FloatArray]]:
        """∂F/∂θ per law parameter (``alpha``, ``gamma``, ``tau_us``), times × sensors; None
        without ``sensitivities``."""
    @property
    def time_us(self) -> FloatArray: ...
    @property
    def sensors(self) -> IntArray: ...
    @property
    def force(self) -> FloatArray: ...
    @property
    def dforce_dalpha(self) -> Optional[FloatArray]:
        """∂F/∂α (laws laplacian, contact; else None)."""
    @property
    def dforce_dgamma(self) -> Optional[FloatArray]:
        """∂F/∂γ (laws laplacian, contact, dashpot; else None)."""
    @property
    def dforce_dtau_us(self) -> Optional[FloatArray]:
        """∂F/∂τ in N per µs (law kuwabara-kono; else None)."""
    @property
    def dforce_dvelocity(self) -> Optional[FloatArray]: ...
    @property
    def params(self) -> Dict[str, Any]: ...
    @property
    def stats(self) -> Dict[str, Any]: ...

class FitResult:
    """One fitted experiment (or a pooled fit)."""
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Optional[pathlib.Path]: ...
    @property
    def material(self) -> str: ...
    @property
    def law(self) -> LawName:
        """The dissipation law fitted."""
    @property
    def params(self) -> Dict[str, Optional[float]]:
        """The law's parameters and ``<name>_std``, as ``granfit compare --json`` writes them."""
    @property
    def alpha(self) -> Optional[float]:
        """α̂ (the dashpot's fixed 1; None for kuwabara-kono)."""
    @property
    def gamma(self) -> Optional[float]:
        """γ̂ (None for kuwabara-kono)."""
    @property
    def alpha_std(self) -> Optional[float]: ...
    @property
    def gamma_std(self) -> Optional[float]: ...
    @property
    def tau_us(self) -> Optional[float]:
        """Kuwabara–Kono's τ̂ (µs; None for the other laws)."""
    @property
    def tau_us_std(self) -> Optional[float]: ...
    @property
    def correlation(self) -> Optional[float]: ...
    @property
    def converged(self) -> bool: ...
    @property
    def status(self) -> Literal["converged", "max_iterations", "stalled"]: ...
    @property
    def iterations(self) -> int: ...
    @property
    def simulations(self) -> int: ...
    @property
    def seconds(self) -> float: ...
    @property
    def sensors(self) -> List[int]: ...
    @property
    def D(self) -> Optional[float]: ...
    @property
    def trigger_offset_us(self) -> Optional[float]: ...
    @property
    def trigger_offset_std_us(self) -> Optional[float]: ...
    @property
    def impact_velocity_m_s(self) -> Optional[float]: ...
    @property
    def impact_velocity_std_m_s(self) -> Optional[float]: ...
    @property
    def gains(self) -> Dict[int, float]: ...
    @property
    def gains_std(self) -> Dict[int, Optional[float]]: ...
    @property
    def rc_us(self) -> Optional[float]: ...
    @property
    def rc_std_us(self) -> Optional[float]: ...
    @property
    def parameter_names(self) -> List[str]: ...
    @property
    def covariance(self) -> Optional[FloatArray]: ...
    @property
    def paper(self) -> Optional[Dict[str, Any]]: ...
    @property
    def budget(self) -> Optional[Dict[str, Any]]: ...
    @property
    def goodness_of_fit(self) -> Optional[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]:
        """The CLI's ``granfit fit --json`` object for this experiment."""
    def to_json(self) -> str: ...

class Table:
    """Table I per material, as ``granfit table``."""
    @property
    def text(self) -> str: ...
    @property
    def rows(self) -> List[Dict[str, Any]]: ...
    @property
    def errors(self) -> List[Dict[str, str]]: ...
    @property
    def results(self) -> List[FitResult]: ...
    @property
    def csv(self) -> Optional[pathlib.Path]: ...
    def to_dict(self) -> Dict[str, Any]: ...

def load(path: PathLike) -> Union[Experiment, List[Experiment]]: ...
def load_dir(path: Union[PathLike, Sequence[PathLike]]) -> List[Experiment]: ...
def simulate(
    target: Union[Experiment, Scene],
    alpha: Optional[float] = None,
    gamma: Optional[float] = None,
    *,
    law: LawName = "laplacian",
    tau_us: Optional[float] = None,
    rtol: Optional[float] = None,
    sensors: Optional[Union[Sequence[int], str]] = None,
    until_us: Optional[float] = None,
    step_us: float = 0.2,
    times_us: Optional[npt.ArrayLike] = None,
    sensitivities: bool = False,
    velocity_sensitivity: bool = False,
    rc_us: Optional[float] = None,
    velocity: Optional[float] = None,
) -> Simulation: ...

Target = Union[Experiment, PathLike]
Nuisances = Union[str, Sequence[Literal["velocity", "gains", "rc"]]]

# The keywords of fit, table, compare and profile below are the library's option tables in
# their order (python/tests/test_options.py checks them against granfit._granfit._options).

@overload
def fit(
    target: Union[Experiment, str],
    *,
    sensors: Optional[Union[Sequence[int], str]] = None,
    law: LawName = "laplacian",
    alpha0: Optional[float] = None,
    gamma0: Optional[float] = None,
    tau0_us: Optional[float] = None,
    tau_bounds_us: Optional[Tuple[float, float]] = None,
    solver: Literal["gn", "lbfgs"] = "gn",
    structure: Literal["auto", "dense", "arrow"] = "auto",
    bounds: Optional[Tuple[float, float, float, float]] = None,
    window_us: Optional[float] = None,
    weights: Optional[Tuple[float, float]] = None,
    rtol: Optional[float] = None,
    final_rtol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    covariance: Literal["hac", "white"] = "hac",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
    trigger_bound_us: Optional[float] = None,
    fix: Optional[Nuisances] = None,
    free: Optional[Nuisances] = None,
    shared_gains: bool = False,
    numerical_budget: Literal["auto", "always", "never"] = "auto",
    protocol: Literal["joint", "paper"] = "joint",
    pooled: bool = False,
    errors: Literal["raise", "return"] = "raise",
    executor: Optional[Any] = None,
) -> FitResult: ...
@overload
def fit(
    target: Sequence[Target],
    **options: Any,
) -> List[Union[FitResult, GranfitError]]: ...
def table(
    target: Union[Target, Sequence[Target]],
    *,
    sensors: Optional[Union[Sequence[int], str]] = None,
    law: LawName = "laplacian",
    alpha0: Optional[float] = None,
    gamma0: Optional[float] = None,
    tau0_us: Optional[float] = None,
    tau_bounds_us: Optional[Tuple[float, float]] = None,
    solver: Literal["gn", "lbfgs"] = "gn",
    structure: Literal["auto", "dense", "arrow"] = "auto",
    bounds: Optional[Tuple[float, float, float, float]] = None,
    window_us: Optional[float] = None,
    weights: Optional[Tuple[float, float]] = None,
    rtol: Optional[float] = None,
    final_rtol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    covariance: Literal["hac", "white"] = "hac",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
    trigger_bound_us: Optional[float] = None,
    fix: Optional[Nuisances] = None,
    free: Optional[Nuisances] = None,
    shared_gains: bool = False,
    numerical_budget: Literal["auto", "always", "never"] = "auto",
    csv: Optional[PathLike] = None,
    paper: bool = False,
    no_pooled: bool = False,
    errors: Literal["raise", "return"] = "raise",
) -> Table:
    """Table I per material, as ``granfit table`` (a law with alpha and gamma only)."""
def compare(
    target: Union[Target, Sequence[Target]],
    *,
    sensors: Optional[Union[Sequence[int], str]] = None,
    law: LawName = "laplacian",
    alpha0: Optional[float] = None,
    gamma0: Optional[float] = None,
    tau0_us: Optional[float] = None,
    tau_bounds_us: Optional[Tuple[float, float]] = None,
    solver: Literal["gn", "lbfgs"] = "gn",
    structure: Literal["auto", "dense", "arrow"] = "auto",
    bounds: Optional[Tuple[float, float, float, float]] = None,
    window_us: Optional[float] = None,
    weights: Optional[Tuple[float, float]] = None,
    rtol: Optional[float] = None,
    final_rtol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    covariance: Literal["hac", "white"] = "hac",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
    trigger_bound_us: Optional[float] = None,
    fix: Optional[Nuisances] = None,
    free: Optional[Nuisances] = None,
    shared_gains: bool = False,
    numerical_budget: Literal["auto", "always", "never"] = "auto",
    laws: Optional[Union[str, Sequence[LawName]]] = None,
    executor: Optional[Any] = None,
) -> Dict[str, Any]:
    """Every law of ``laws`` (default all four) fitted to every experiment and ranked by BIC
    with Akaike weights: the ``granfit compare --json`` document (``law`` must stay the
    default: each law of ``laws`` is fitted)."""
def profile(
    target: Union[Experiment, PathLike],
    *,
    params: Optional[Union[str, Sequence[Literal["alpha", "gamma", "tau_us"]]]] = None,
    points: int = 10,
    width_sd: float = 4.0,
    sensors: Optional[Union[Sequence[int], str]] = None,
    law: LawName = "laplacian",
    alpha0: Optional[float] = None,
    gamma0: Optional[float] = None,
    tau0_us: Optional[float] = None,
    tau_bounds_us: Optional[Tuple[float, float]] = None,
    solver: Literal["gn", "lbfgs"] = "gn",
    structure: Literal["auto", "dense", "arrow"] = "auto",
    bounds: Optional[Tuple[float, float, float, float]] = None,
    window_us: Optional[float] = None,
    weights: Optional[Tuple[float, float]] = None,
    rtol: Optional[float] = None,
    final_rtol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    covariance: Literal["hac", "white"] = "hac",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
    trigger_bound_us: Optional[float] = None,
    fix: Optional[Nuisances] = None,
    free: Optional[Nuisances] = None,
    shared_gains: bool = False,
    numerical_budget: Literal["auto", "always", "never"] = "auto",
    executor: Optional[Any] = None,
) -> Dict[str, Any]:
    """Profile likelihoods of the law's parameters with their 95 % intervals beside the Wald
    intervals: the ``granfit profile --json`` document."""
def design(
    scene: Union[Experiment, PathLike],
    *,
    alpha: Optional[float] = None,
    gamma: Optional[float] = None,
    tau_us: Optional[float] = None,
    noise_n: Optional[float] = None,
    noise_frac: float = 0.01,
    noise_rho: float = 0.0,
    until_us: Optional[float] = None,
    step_us: float = 0.2,
    velocities: Optional[Sequence[float]] = None,
    shots: int = 1,
    choose_sensors: Optional[int] = None,
    candidates: Optional[Union[Sequence[int], str]] = None,
    target: Literal["alpha", "gamma", "det"] = "alpha",
    velocity_sd_m_s: Optional[float] = None,
    gain_sd: Optional[float] = None,
    tolerance: Optional[str] = None,
    sensors: Optional[Union[Sequence[int], str]] = None,
    law: LawName = "laplacian",
    alpha0: Optional[float] = None,
    gamma0: Optional[float] = None,
    tau0_us: Optional[float] = None,
    tau_bounds_us: Optional[Tuple[float, float]] = None,
    solver: Literal["gn", "lbfgs"] = "gn",
    structure: Literal["auto", "dense", "arrow"] = "auto",
    bounds: Optional[Tuple[float, float, float, float]] = None,
    window_us: Optional[float] = None,
    weights: Optional[Tuple[float, float]] = None,
    rtol: Optional[float] = None,
    final_rtol: Optional[float] = None,
    max_iterations: Optional[int] = None,
    covariance: Literal["hac", "white"] = "hac",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
    trigger_bound_us: Optional[float] = None,
    fix: Optional[Nuisances] = None,
    free: Optional[Nuisances] = None,
    shared_gains: bool = False,
    numerical_budget: Literal["auto", "always", "never"] = "auto",
) -> Dict[str, Any]:
    """The standard deviations ``granfit.fit`` would report on a recording of the scene, before
    it is recorded: the ``granfit design --json`` document."""
def sample(
    target: Union[Experiment, PathLike, Sequence[Union[Experiment, PathLike]]],
    *,
    chains: int = 4,
    draws: int = 1000,
    tune: int = 1000,
    seed: int = 1,
    max_depth: int = 10,
    prior: Optional[Union[str, Sequence[str]]] = None,
    pooled: bool = False,
    **fit_options: Any,
) -> Dict[str, Any]:
    """The posterior of the law's parameters and the nuisances, sampled with NUTS: the ``granfit
    sample --json`` document with ``posterior`` and ``sample_stats`` (numpy arrays of shape
    (chains, draws)) for ``arviz.from_dict``."""
@overload
def synth(out_dir: PathLike, *, paper: Literal[True], seed: int = 1, force: bool = False, **settings: Any) -> List[pathlib.Path]: ...
@overload
def synth(
    out_dir: PathLike,
    *,
    paper: Literal[False] = False,
    scene: Optional[Union[PathLike, Experiment, Scene]] = None,
    material: Optional[Literal["steel", "ptfe", "teflon", "brass"]] = None,
    beads: Optional[int] = None,
    radius_mm: Optional[float] = None,
    no_wall: bool = False,
    velocity: Optional[float] = None,
    law: Optional[LawName] = None,
    alpha: Optional[float] = None,
    gamma: Optional[float] = None,
    tau_us: Optional[float] = None,
    sensors: Optional[Union[Sequence[int], str]] = None,
    name: Optional[str] = None,
    campaign: Optional[str] = None,
    velocities: Optional[Sequence[float]] = None,
    repeats: Optional[int] = None,
    step_us: float = 0.2,
    record_us: Optional[float] = None,
    noise: float = 0.01,
    gain_sd: float = 0.0,
    baseline_n: float = 0.0,
    baseline_sd_n: float = 0.0,
    trigger_offset_us: float = 0.0,
    resolution_n: float = 1e-4,
    rtol: float = 1e-10,
    velocity_error: float = 0.0,
    velocity_sd_m_s: Optional[float] = None,
    rc_us: Optional[float] = None,
    rc_stated_us: Optional[float] = None,
    rc_sd_us: Optional[float] = None,
    noise_rho: float = 0.0,
    gain_sd_stated: Optional[float] = None,
    seed: int = 1,
    force: bool = False,
) -> pathlib.Path: ...

Axis = Union[str, Tuple[float, float, int]]

class ScanResult:
    """The result of ``scan``: the maps of D (Eq. 2) and Δ_n (Eq. 3) on the (α, γ) grid, their
    valleys, the paper's estimate and the derivative-based fit beside it."""
    @property
    def name(self) -> str: ...
    @property
    def alpha(self) -> Optional[float]:
        """The paper's estimate of α: the sensors' valley intersections averaged."""
    @property
    def gamma(self) -> Optional[float]:
        """The paper's estimate of γ."""
    @property
    def alpha_step(self) -> float:
        """Grid spacing in α (the resolution of the paper's estimate)."""
    @property
    def gamma_step(self) -> float: ...
    @property
    def alpha_axis(self) -> FloatArray:
        """The α grid values (the maps' columns)."""
    @property
    def gamma_axis(self) -> FloatArray:
        """The γ grid values (the maps' rows)."""
    @property
    def map_names(self) -> List[str]:
        """``"D"``, then ``"delta_bead_<n>"`` per scanned sensor."""
    @property
    def D(self) -> FloatArray:
        """The map of D, γ rows × α columns; NaN where a grid point failed to simulate."""
    @property
    def delta(self) -> Dict[int, FloatArray]:
        """The maps of Δ_n by sensor bead, γ rows × α columns."""
    @property
    def valley_d(self) -> FloatArray:
        """The valley of D: rows of (α, γ_min(α), D there)."""
    @property
    def sensors(self) -> List[Dict[str, Any]]:
        """Per scanned sensor: bead, alpha, gamma (the valleys' intersection), crossed, and
        valley (rows of (α, γ_min(α), Δ_n there))."""
    @property
    def fit(self) -> FitResult:
        """The derivative-based fit the grid is centred on."""
    @property
    def failed_points(self) -> int: ...
    @property
    def seconds(self) -> float: ...
    @property
    def out(self) -> Optional[pathlib.Path]:
        """The output folder (None: nothing was written)."""
    @property
    def files(self) -> List[pathlib.Path]:
        """The files written into ``out``."""
    def to_dict(self) -> Dict[str, Any]:
        """The CLI's ``estimate.json``: name, paper_estimate, fit, grid, seconds."""
    def to_json(self) -> str: ...

def scan(
    exp_or_path: Union[Experiment, PathLike],
    *,
    alpha: Optional[Axis] = None,
    gamma: Optional[Axis] = None,
    sensor: Optional[int] = None,
    out: Optional[PathLike] = None,
    law: Literal["laplacian", "contact"] = "laplacian",
    rtol: float = 1e-07,
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
) -> ScanResult:
    """Maps D and Δ_n on an (α, γ) grid, as ``granfit scan`` (writes its files only with
    ``out``)."""

def plot(
    exp_or_path: Union[Experiment, PathLike],
    out: PathLike,
    *,
    alpha: Optional[float] = None,
    gamma: Optional[float] = None,
    sensors: Optional[Union[Sequence[int], str]] = None,
    compare: Optional[Union[str, Sequence[Tuple[float, float]]]] = None,
    law: LawName = "laplacian",
    baseline: Literal["pre-pulse", "none"] = "pre-pulse",
    fit_trigger: bool = False,
) -> List[pathlib.Path]:
    """Writes the paper's validation figures, as ``granfit plot``; the paths written."""
