"""Shared helpers: the rrs3 command line the tests compare with, and seeded states."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import rrs3

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("RRS3_BIN", str(ROOT / "target" / "release" / "rrs3"))

# Relative agreement asked of every comparison with the command line; the absolute floor only
# covers quantities that are zero up to round-off (a few ulps of the largest number around).
RTOL = 1e-12


def run_cli(*args, check=True):
    """Runs the rrs3 binary; returns the completed process (text)."""
    if not os.path.exists(BIN):
        pytest.fail(f"{BIN}: the rrs3 binary is missing (cargo build --release)")
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"rrs3 {' '.join(map(str, args))} failed: {p.stderr}")
    return p


def cli_json(*args):
    return json.loads(run_cli(*args, "--json").stdout)


def read_csv(path):
    """A CSV file with a header as a dict of float columns."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, k] for k, h in enumerate(header)}


def close(a, b, rtol=RTOL, scale=None):
    """|a - b| <= rtol * max(|b|, scale): relative, with the array's own scale as the floor for
    entries that vanish."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    floor = np.max(np.abs(b)) if scale is None else scale
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * floor)


@pytest.fixture(scope="session")
def model():
    return rrs3.Model.default()


def random_states(n, seed, mode_margin=True):
    """n seeded task states around the worked example, inside the workspace of the default
    model: x (m, rad), x_dot, x_ddot."""
    rng = np.random.default_rng(seed)
    x = np.column_stack([
        rng.uniform(0.8, 1.0, n),
        rng.uniform(-0.25, 0.25, n),
        rng.uniform(-0.25, 0.25, n),
    ])
    xd = rng.uniform(-1, 1, (n, 3)) * [0.2, 0.5, 0.5]
    xdd = rng.uniform(-1, 1, (n, 3)) * [1.0, 2.0, 2.0]
    return x, xd, xdd
