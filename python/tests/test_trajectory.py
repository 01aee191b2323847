"""trajectory and simulate against the CSV files of `rrs3 trajectory` and `rrs3 simulate`."""

import numpy as np
import pytest

import rrs3
from conftest import close, read_csv, run_cli

TRAJ = """
description = "heave and tilt"
mode = "ooo"
[[waypoint]]
t = 0.0
z = 0.9
psi_x = 0.0
psi_y = 0.0
[[waypoint]]
t = 0.5
z = 0.95
psi_x = 0.2
psi_y = -0.1
[[waypoint]]
t = 1.0
z = 0.9
psi_x = 0.0
psi_y = 0.1
"""


@pytest.fixture(scope="module")
def cli_trajectory(tmp_path_factory):
    d = tmp_path_factory.mktemp("traj")
    run_cli("trajectory", "--rate", 200, "--out", d)
    return read_csv(d / "trajectory.csv"), d


def test_trajectory_matches_the_csv(model, cli_trajectory):
    ref, _ = cli_trajectory
    r = rrs3.trajectory(model, rate=200)
    n = len(ref["t"])
    assert len(r) == n and r.t.shape == (n,) and r.theta.shape == (n, 3)
    assert r.sphere_forces.shape == (n, 3, 3) and r.mode == "ooo"
    close(r.t, ref["t"])
    groups = {
        "x": ["z", "psi_x", "psi_y"],
        "dependent": ["x", "y", "psi_z"],
        "theta": ["theta1", "theta2", "theta3"],
        "phi": ["phi1", "phi2", "phi3"],
    }
    for attr, names in groups.items():
        for suffix in ("", "_dot", "_ddot"):
            close(getattr(r, attr + suffix), np.column_stack([ref[c + suffix] for c in names]))
    for method in ("virtual_work", "lagrange"):
        close(getattr(r, f"tau_{method}"),
              np.column_stack([ref[f"tau{i}_{method}"] for i in (1, 2, 3)]))
    for i in range(3):
        close(r.sphere_forces[:, i, :],
              np.column_stack([ref[f"f{i + 1}{c}"] for c in "xyz"]),
              scale=np.abs(r.sphere_forces).max())
    close(r.actuator_power, ref["actuator_power"])
    # The residual is round-off: compare it on the scale of the power itself.
    close(r.power_residual, ref["power_residual"], scale=np.abs(ref["actuator_power"]).max())
    close(r.serial_measure, ref["serial_measure"])
    close(r.parallel_measure, ref["parallel_measure"])


def test_trajectory_sources_agree(model, tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(TRAJ)
    from_text = rrs3.trajectory(model, TRAJ, rate=100)
    from_file = rrs3.trajectory(model, p, rate=100)
    rows = [[0.0, 0.9, 0.0, 0.0], [0.5, 0.95, 0.2, -0.1], [1.0, 0.9, 0.0, 0.1]]
    from_rows = rrs3.trajectory(model, np.array(rows), rate=100)
    for r in (from_file, from_rows):
        assert np.array_equal(r.tau_lagrange, from_text.tau_lagrange)
    d = tmp_path / "out"
    run_cli("trajectory", "--file", p, "--rate", 100, "--out", d)
    ref = read_csv(d / "trajectory.csv")
    close(from_text.tau_virtual_work, np.column_stack([ref[f"tau{i}_virtual_work"] for i in (1, 2, 3)]))


def test_trajectory_errors(model):
    with pytest.raises(ValueError, match="at least 2 waypoints"):
        rrs3.trajectory(model, np.array([[0.0, 0.9, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="rate"):
        rrs3.trajectory(model, rate=-1.0)
    # 9 s at 1 MHz: more samples than the limit, named as such.
    with pytest.raises(ValueError, match="samples, more than the limit of 1000000"):
        rrs3.trajectory(model, rate=1e6)
    with pytest.raises(ValueError, match=r"expected shape \(4,\) or \(N, 4\)"):
        rrs3.trajectory(model, np.zeros((3, 3)))
    starts_out = np.array([[0.0, 1.6, 0.0, 0.0], [1.0, 0.9, 0.0, 0.0]])
    with pytest.raises(rrs3.UnreachableError, match="leaves the workspace at t = 0") as e:
        rrs3.trajectory(model, starts_out)
    assert e.value.t == 0.0 and e.value.leg == 1
    near = np.array([[0.0, 0.9, 0.0, 0.0], [1.0, 1.47, 0.0, 0.0]])
    with pytest.raises(rrs3.SingularityError, match="leg singularity") as e:
        rrs3.trajectory(model, near)
    assert e.value.singularity == "serial" and e.value.leg in (1, 2, 3)
    assert e.value.measure < 0.2


def sim_columns(r):
    return {
        "t": r.t, "z_ref": r.x_ref[:, 0], "psi_x_ref": r.x_ref[:, 1], "psi_y_ref": r.x_ref[:, 2],
        "z": r.x[:, 0], "psi_x": r.x[:, 1], "psi_y": r.x[:, 2],
        "z_err": r.error[:, 0], "psi_x_err": r.error[:, 1], "psi_y_err": r.error[:, 2],
        "z_dot": r.x_dot[:, 0], "psi_x_dot": r.x_dot[:, 1], "psi_y_dot": r.x_dot[:, 2],
        "tau1": r.tau[:, 0], "tau2": r.tau[:, 1], "tau3": r.tau[:, 2],
        "saturated": r.saturated.astype(float),
    }


def compare_sim(r, ref):
    got = sim_columns(r)
    assert set(got) == set(ref)
    for k in ref:
        close(got[k], ref[k], scale=max(np.abs(ref[k]).max(), 1e-300))


@pytest.mark.parametrize("args,kwargs", [
    ([], {}),
    (["--controller", "pd", "--payload-error", "0.2", "--torque-limit", "1100"],
     {"controller": "pd", "payload_error": 0.2, "torque_limit": 1100.0}),
    (["--noise-z", "1e-5", "--noise-psi", "0.001", "--seed", "7", "--bandwidth", "30"],
     {"noise_z": 1e-5, "noise_psi": np.radians(0.001), "seed": 7, "bandwidth": 30.0}),
])
def test_simulate_matches_the_csv(model, tmp_path, args, kwargs):
    p = tmp_path / "t.toml"
    p.write_text(TRAJ)
    run_cli("simulate", "--file", p, *args, "--out", tmp_path / "sim")
    ref = read_csv(tmp_path / "sim" / "simulation.csv")
    r = rrs3.simulate(model, p, **kwargs)
    assert r.completed and r.stopped is None and r.plant == "reduced"
    assert r.x.shape == (len(r), 3) and r.saturated.dtype == np.bool_
    compare_sim(r, ref)


def test_open_loop_replay_matches_the_csv(model, tmp_path, cli_trajectory):
    ref_traj, d = cli_trajectory
    run_cli("simulate", "--torques", d / "trajectory.csv", "--engine", "multibody",
            "--rate", 200, "--out", tmp_path / "open")
    ref = read_csv(tmp_path / "open" / "simulation.csv")
    torques = np.column_stack([ref_traj["t"]] + [ref_traj[f"tau{i}_virtual_work"] for i in (1, 2, 3)])
    r = rrs3.simulate(model, torques=torques, engine="multibody", rate=200)
    assert r.plant == "multibody"
    compare_sim(r, ref)


def test_simulate_errors(model):
    with pytest.raises(ValueError, match="unknown controller 'lqr'"):
        rrs3.simulate(model, controller="lqr")
    with pytest.raises(ValueError, match="unknown engine"):
        rrs3.simulate(model, engine="ode45")
    with pytest.raises(ValueError, match="substeps"):
        rrs3.simulate(model, substeps=0)
    with pytest.raises(ValueError, match="the table covers"):
        rrs3.simulate(model, torques=[[0.0, 0, 0, 0], [1.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="payload error = -2"):
        rrs3.simulate(model, payload_error=-2.0)
