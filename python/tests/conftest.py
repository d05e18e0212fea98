"""Shared fixtures: the repository's paths and the Rust CLI binary (for reference outputs)."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
PAPER = REPO / "data" / "paper"


def cli_binary():
    """The `granfit` CLI built by `cargo build --release` in the repository root (or
    $GRANFIT_BIN), or None."""
    env = os.environ.get("GRANFIT_BIN")
    if env:
        return pathlib.Path(env)
    for candidate in (REPO / "target" / "release" / "granfit", shutil.which("granfit")):
        if candidate and pathlib.Path(candidate).is_file():
            return pathlib.Path(candidate)
    return None


@pytest.fixture
def cli():
    b = cli_binary()
    if b is None:
        pytest.skip(
            "no granfit CLI binary: run `cargo build --release` in the repository root "
            "(or set GRANFIT_BIN) to compare with the CLI's output"
        )
    return b


@pytest.fixture(scope="session")
def steel01():
    import granfit

    return granfit.load(PAPER / "steel-01.toml")


def synth_campaign(tmp_path, velocities=(1.0, 1.4), repeats=2, **extra):
    """A small steel campaign "run" (30 beads, sensors 5, 12, 20, velocity sd stated) written
    into tmp_path by granfit.synth; returns the campaign file's path."""
    import granfit

    return granfit.synth(
        tmp_path,
        material="steel",
        beads=30,
        sensors=[5, 12, 20],
        alpha=1.7,
        gamma=-5.0,
        velocities=list(velocities),
        repeats=repeats,
        campaign="run",
        velocity_sd_m_s=0.02,
        **extra,
    )
