"""workspace_map against `rrs3 workspace --z Z --out DIR --json` (summary and map.csv), and
workspace against `rrs3 workspace --json` (the 3-D study)."""

import csv
import json

import numpy as np
import pytest

import rrs3
from conftest import close, run_cli

N = 21
TILT_DEG = 30.0
MEASURES = ["serial", "parallel", "conditioning", "speed_ratio_max", "speed_ratio_min"]


def read_map_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    def col(name):
        return np.array([float(r[name]) if r[name] != "" else np.nan for r in rows])
    return {k: col(k) for k in rows[0]}


@pytest.mark.parametrize("z,mode", [(0.9, "ooo"), (0.9, "oio")])
def test_workspace_map_matches_map_csv_and_summary(model, tmp_path, z, mode):
    out = json.loads(run_cli("workspace", "--z", z, "--mode", mode, "--resolution", N,
                             "--tilt-max", TILT_DEG, "--out", tmp_path, "--json").stdout)
    csvcols = read_map_csv(tmp_path / "map.csv")
    m = rrs3.workspace_map(model, z, mode=mode, tilt_max=np.radians(TILT_DEG), resolution=N)
    assert isinstance(m, rrs3.WorkspaceMap) and isinstance(m.loci, rrs3.Loci)
    assert m.resolution == N and "WorkspaceMap(" in repr(m)
    for k in ["psi_x", "psi_y", "tilt", "azimuth", *MEASURES]:
        a = getattr(m, k)
        assert a.shape == (N, N) and a.dtype == np.float64, k
        b = csvcols[k].reshape(N, N)
        assert (np.isnan(a) == np.isnan(b)).all(), k
        ok = ~np.isnan(b)
        close(a[ok], b[ok], scale=max(np.abs(b[ok]).max(), 1.0))
    for i, k in enumerate(["margin_theta", "margin_elbow", "margin_cone"]):
        b = csvcols[k].reshape(N, N)
        a = m.margins[:, :, i]
        assert (np.isnan(a) == np.isnan(b)).all(), k
    for i in range(3):
        b = csvcols[f"tau_static_{i + 1}"].reshape(N, N)
        a = m.tau_static[:, :, i]
        ok = ~np.isnan(b)
        assert (np.isnan(a) == np.isnan(b)).all()
        close(a[ok], b[ok])
    for k in ["reachable", "usable"]:
        assert getattr(m, k).dtype == np.bool_ and getattr(m, k).shape == (N, N)
        assert (getattr(m, k) == (csvcols[k].reshape(N, N) == 1)).all(), k
    assert m.margins.shape == m.tau_static.shape == m.leg_reach.shape == (N, N, 3)
    assert m.unreachable_leg.dtype == np.int64
    assert ((m.unreachable_leg == 0) == m.reachable).all()
    close(m.psi, m.psi_x[:, 0])
    close(m.area, out["area_rad2"])
    assert m.z == z and m.mode == mode
    for kind in ("parallel", "serial"):
        ours, theirs = getattr(m.loci, kind), out["loci"][kind]
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs):
            assert a.dtype == np.float64 and a.shape == (len(b), 2)
            close(a, np.array(b), scale=np.pi)


def test_workspace_map_nan_where_unreachable(model):
    m = rrs3.workspace_map(model, 1.3, resolution=11)  # partly out of reach
    far = ~m.reachable
    assert far.any() and (~far).any()
    for k in MEASURES + ["det_a"]:
        assert np.isnan(getattr(m, k)[far]).all(), k
    assert not m.usable[far].any()


def test_workspace_map_errors(model):
    with pytest.raises(ValueError, match="resolution|nodes|3"):
        rrs3.workspace_map(model, 0.9, resolution=2)
    with pytest.raises(ValueError):
        rrs3.workspace_map(model, 0.9, tilt_max=2.0)
    with pytest.raises(ValueError, match="min_serial"):
        rrs3.workspace_map(model, 0.9, min_serial=-1.0)
    with pytest.raises(ValueError, match="z"):
        rrs3.workspace_map(model, float("nan"))
    with pytest.raises(ValueError, match="mode"):
        rrs3.workspace_map(model, 0.9, mode="oox")


def test_workspace_matches_the_command_line(model):
    out = json.loads(run_cli("workspace", "--tilt-max", TILT_DEG, "--json").stdout)
    w = rrs3.workspace(model, tilt_max=np.radians(TILT_DEG))
    assert isinstance(w, rrs3.WorkspaceStudy) and "WorkspaceStudy(" in repr(w)
    close(w.heave_range, out["heave_range_m"])
    by_z = np.array(out["tilt_capacity_by_z"])
    area_by_z = np.array(out["area_by_z"])
    assert w.heights.shape == (41,) and w.heights.dtype == np.float64
    close(w.heights, by_z[:, 0])
    close(w.tilt_capacity, by_z[:, 1])
    close(w.areas, area_by_z[:, 1])
    close(w.volume, out["volume_m_rad2"])
    close(w.best_z, out["best_z_m"])
    close(w.best_tilt_capacity, out["best_tilt_capacity_rad"])
    close(w.home, np.array(out["home"]), scale=1.0)
    assert w.mode == out["mode"]


def test_workspace_errors(model):
    with pytest.raises(ValueError, match="heights"):
        rrs3.workspace(model, n_heights=1)
    with pytest.raises(ValueError, match="min_parallel"):
        rrs3.workspace(model, min_parallel=2.0)
