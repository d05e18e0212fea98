"""granfit.scan and granfit.plot: the paper's D/Δ maps and the validation figures, as the CLI's
`granfit scan` and `granfit plot` compute and write them."""

import json
import pathlib
import subprocess

import numpy as np
import pytest

import granfit
from conftest import PAPER

STEEL03 = PAPER / "steel-03.toml"


@pytest.fixture(scope="module")
def steel03_fit():
    return granfit.fit(STEEL03)


def small_grid(r):
    """A 5 × 5 grid around the fit (the default's shape, narrower, to stay fast)."""
    return (r.alpha - 0.1, r.alpha + 0.1, 5), (1.1 * r.gamma, 0.9 * r.gamma, 5)


@pytest.fixture(scope="module")
def steel03_scan(steel03_fit):
    alpha, gamma = small_grid(steel03_fit)
    return granfit.scan(STEEL03, alpha=alpha, gamma=gamma)


def test_paper_estimate_agrees_with_the_fit_within_the_grid_spacing(steel03_scan, steel03_fit):
    s = steel03_scan
    assert s.name == "steel-03"
    assert len(s.sensors) == 4
    assert all(x["crossed"] for x in s.sensors)
    assert abs(s.alpha - steel03_fit.alpha) <= s.alpha_step
    assert abs(s.gamma - steel03_fit.gamma) <= s.gamma_step
    # The fit beside it is the same fit.
    assert s.fit.alpha == pytest.approx(steel03_fit.alpha, rel=1e-9)
    assert s.fit.gamma == pytest.approx(steel03_fit.gamma, rel=1e-9)
    # The paper's estimate is the mean of the sensors' intersections.
    assert s.alpha == pytest.approx(np.mean([x["alpha"] for x in s.sensors]))
    assert s.gamma == pytest.approx(np.mean([x["gamma"] for x in s.sensors]))


def test_scan_arrays(steel03_scan, steel03_fit):
    s = steel03_scan
    (a0, a1, _), (g0, g1, _) = small_grid(steel03_fit)
    np.testing.assert_allclose(s.alpha_axis, np.linspace(a0, a1, 5))
    np.testing.assert_allclose(s.gamma_axis, np.linspace(g0, g1, 5))
    assert s.D.shape == (5, 5) and s.D.dtype == np.float64
    beads = [x["bead"] for x in s.sensors]
    assert sorted(s.delta) == sorted(beads)
    assert s.map_names == ["D"] + [f"delta_bead_{b}" for b in beads]
    for m in s.delta.values():
        assert m.shape == (5, 5) and np.all(np.isfinite(m))
    assert s.valley_d.shape == (5, 3)
    np.testing.assert_allclose(s.valley_d[:, 0], s.alpha_axis)
    for x in s.sensors:
        assert x["valley"].shape == (5, 3)
    assert s.failed_points == 0
    assert s.out is None and s.files == []
    assert "steel-03" in repr(s)


def test_to_dict_is_the_estimate_json(steel03_scan):
    d = steel03_scan.to_dict()
    assert set(d) == {"name", "paper_estimate", "fit", "grid", "seconds"}
    assert d["paper_estimate"]["alpha"] == steel03_scan.alpha
    assert d["grid"]["alpha"]["n"] == 5
    assert json.loads(steel03_scan.to_json()) == d


def keys(d):
    """The nested key structure of a JSON object (lists: that of their first item)."""
    if isinstance(d, dict):
        return {k: keys(v) for k, v in d.items()}
    if isinstance(d, list):
        return [keys(d[0])] if d else []
    return None


def axis_flag(a):
    return f"{a[0]!r}:{a[1]!r}:{a[2]}"


def test_scan_writes_the_cli_files(tmp_path, steel03_fit):
    alpha, gamma = small_grid(steel03_fit)
    out = tmp_path / "py"
    s = granfit.scan(str(STEEL03), alpha=axis_flag(alpha), gamma=axis_flag(gamma), out=out)
    assert s.out == out
    names = {p.name for p in out.iterdir()}
    expected = {"grid.csv", "valleys.csv", "estimate.json"} | {
        f"{m}.{ext}" for m in s.map_names for ext in ("svg", "png")
    }
    assert names == expected
    assert {p.name for p in s.files} == expected
    assert all(isinstance(p, pathlib.Path) for p in s.files)
    written = json.loads((out / "estimate.json").read_text())
    assert keys(written) == keys(s.to_dict())
    assert written["paper_estimate"] == s.to_dict()["paper_estimate"]
    grid = (out / "grid.csv").read_text().splitlines()
    assert grid[0] == ",".join(["alpha", "gamma"] + s.map_names)
    assert len(grid) == 1 + 25


def test_scan_matches_the_cli(tmp_path, steel03_fit, cli):
    alpha, gamma = small_grid(steel03_fit)
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    s = granfit.scan(STEEL03, alpha=axis_flag(alpha), gamma=axis_flag(gamma), out=py_out)
    subprocess.run(
        [str(cli), "scan", str(STEEL03), "--alpha", axis_flag(alpha), "--gamma",
         axis_flag(gamma), "--out", str(cli_out)],
        check=True, capture_output=True,
    )
    ref = json.loads((cli_out / "estimate.json").read_text())
    assert keys(s.to_dict()) == keys(ref)
    assert sorted(p.name for p in py_out.iterdir()) == sorted(p.name for p in cli_out.iterdir())
    assert s.alpha == pytest.approx(ref["paper_estimate"]["alpha"], rel=1e-9)
    assert s.gamma == pytest.approx(ref["paper_estimate"]["gamma"], rel=1e-9)
    assert (py_out / "grid.csv").read_text() == (cli_out / "grid.csv").read_text()


def test_scan_one_sensor(steel03_fit):
    alpha, gamma = small_grid(steel03_fit)
    s = granfit.scan(STEEL03, alpha=alpha, gamma=gamma, sensor=24, rtol=1e-6)
    assert [x["bead"] for x in s.sensors] == [24]
    assert list(s.delta) == [24]


def plot_names(sensors):
    stems = ["peaks_along_chain", "velocity_vs_force", "residuals"] + [
        f"force_bead_{b}" for b in sensors
    ]
    return [f"{s}.{ext}" for s in stems for ext in ("svg", "png")]


def test_plot_writes_the_cli_figures(tmp_path):
    exp = granfit.load(STEEL03)
    paths = granfit.plot(exp, tmp_path / "fit")
    assert all(isinstance(p, pathlib.Path) and p.is_file() for p in paths)
    sensors = list(exp.sensors)
    assert [p.name for p in paths] == plot_names([sensors[1], sensors[-2]])
    assert sorted(p.name for p in (tmp_path / "fit").iterdir()) == sorted(p.name for p in paths)
    given = granfit.plot(str(STEEL03), tmp_path / "given", alpha=1.8, gamma=-5.58,
                         sensors="9,24", compare=[(1.0, -5.58)])
    assert [p.name for p in given] == plot_names([9, 24])


def test_plot_matches_the_cli(tmp_path, cli):
    paths = granfit.plot(STEEL03, tmp_path / "py", sensors=[16, 56], compare="1,-5.5;1.4,-5.5")
    subprocess.run(
        [str(cli), "plot", str(STEEL03), "--out", str(tmp_path / "cli"), "--sensors", "16,56",
         "--compare", "1,-5.5;1.4,-5.5"],
        check=True, capture_output=True,
    )
    assert sorted(p.name for p in paths) == sorted(p.name for p in (tmp_path / "cli").iterdir())


def test_bad_input(tmp_path, steel03_fit):
    alpha, gamma = small_grid(steel03_fit)
    with pytest.raises(granfit.GranfitError, match="nope.toml"):
        granfit.scan(tmp_path / "nope.toml")
    with pytest.raises(granfit.GranfitError, match="nope.toml"):
        granfit.plot(tmp_path / "nope.toml", tmp_path / "out")
    with pytest.raises(granfit.GranfitError, match="alpha"):
        granfit.scan(STEEL03, alpha="1:2", gamma=gamma)
    with pytest.raises(granfit.GranfitError, match="gamma"):
        granfit.scan(STEEL03, alpha=alpha, gamma=(1.0, 2.0))
    with pytest.raises(granfit.GranfitError, match="rtol"):
        granfit.scan(STEEL03, alpha=alpha, gamma=gamma, rtol=2.0)
    with pytest.raises(granfit.GranfitError, match="99"):
        granfit.scan(STEEL03, alpha=alpha, gamma=gamma, sensor=99)
    with pytest.raises(granfit.GranfitError, match="sensor"):
        granfit.scan(STEEL03, alpha=alpha, gamma=gamma, sensor=0)
    with pytest.raises(granfit.GranfitError, match="baseline"):
        granfit.scan(STEEL03, alpha=alpha, gamma=gamma, baseline="median")
    with pytest.raises(granfit.GranfitError, match="together"):
        granfit.plot(STEEL03, tmp_path / "out", alpha=1.8)
    with pytest.raises(granfit.GranfitError, match="alpha"):
        granfit.plot(STEEL03, tmp_path / "out", alpha=-1.0, gamma=-5.0)
    with pytest.raises(granfit.GranfitError, match="compare"):
        granfit.plot(STEEL03, tmp_path / "out", alpha=1.8, gamma=-5.5, compare="1.4")
    with pytest.raises(granfit.GranfitError, match="99"):
        granfit.plot(STEEL03, tmp_path / "out", alpha=1.8, gamma=-5.5, sensors=[99])
    # Nothing is written over an input.
    with pytest.raises(granfit.GranfitError, match="input"):
        scan_over_input(tmp_path, alpha, gamma)


def scan_over_input(tmp_path, alpha, gamma):
    """Scans a manifest whose recording is called grid.csv into its own folder (which would
    overwrite that recording)."""
    src = STEEL03.read_text()
    traces = (PAPER / "steel-03.csv").read_bytes()
    (tmp_path / "grid.csv").write_bytes(traces)
    (tmp_path / "m.toml").write_text(src.replace('"steel-03.csv"', '"grid.csv"'))
    granfit.scan(tmp_path / "m.toml", alpha=alpha, gamma=gamma, out=tmp_path)


def test_wrong_types_are_type_errors(tmp_path):
    with pytest.raises(TypeError):
        granfit.scan(42)
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, alpha=1.5)
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, sensor="24")
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, rtol="small")
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, fit_trigger="yes")
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, baseline=1)
    with pytest.raises(TypeError):
        granfit.scan(STEEL03, bogus=1)
    with pytest.raises(TypeError):
        granfit.plot(STEEL03, 42)
    with pytest.raises(TypeError):
        granfit.plot(STEEL03, tmp_path, alpha="1.8", gamma=-5.5)
    with pytest.raises(TypeError):
        granfit.plot(STEEL03, tmp_path, compare=1.4)
