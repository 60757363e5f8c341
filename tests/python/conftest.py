"""Fixtures of the Python module's tests: the program's binary (to compare
with `tissue run`) and small scenes that run in a second or two."""

import os
import pathlib
import subprocess

import pytest

import tissue

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def tissue_bin():
    """The command-line program, built by `cargo build --release` (or
    named by TISSUE_BIN); a test that needs it fails without it."""
    path = pathlib.Path(os.environ.get("TISSUE_BIN", ROOT / "target" / "release" / "tissue"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `cargo build --release` first (or set TISSUE_BIN)")
    return path


def cli(binary, *args, check=True):
    """Runs the program; returns the completed process."""
    p = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"tissue {' '.join(map(str, args))} failed:\n{p.stderr}")
    return p


def small(kind="avm", **extra):
    """A small scene of `kind`: 100 cells, 40 time units, lags up to 20
    (short runs, full pipeline)."""
    base = {
        "avm": "configs/avm.toml",
        "avm-cycling": "configs/avm-cycling.toml",
        "tvm": "configs/tvm.toml",
        "spv": "configs/spv.toml",
    }[kind]
    settings = {
        "model.n_cells": 100,
        "run.duration": 40.0,
        "run.relax": 5.0,
        "observe.dynamics.max_lag": 20.0,
    }
    settings.update(extra)
    return tissue.Scene.from_file(ROOT / base, settings)
