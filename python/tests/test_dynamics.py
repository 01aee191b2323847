"""inverse_dynamics against `rrs3 dynamics` (CSV batches and --json), shapes, threads."""

import threading

import numpy as np
import pytest

import rrs3
from conftest import cli_json, close, random_states, read_csv, run_cli

COLUMNS = "z,psi_x,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot"


def write_states(path, x, xd, xdd):
    rows = np.hstack([x, xd, xdd])
    with open(path, "w") as f:
        f.write(COLUMNS + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


@pytest.mark.parametrize("method,mode,n", [
    ("virtual-work", "ooo", 600),
    ("lagrange", "ooo", 300),
    ("multibody", "ooo", 60),
    ("virtual-work", "ioi", 300),
    ("lagrange", "oii", 100),
])
def test_batches_match_the_command_line(model, tmp_path, method, mode, n):
    x, xd, xdd = random_states(n, seed=hash((method, mode)) % 1000)
    write_states(tmp_path / "in.csv", x, xd, xdd)
    run_cli("dynamics", "--states", tmp_path / "in.csv", "--out", tmp_path / "out.csv",
            "--method", method, "--mode", mode)
    ref = read_csv(tmp_path / "out.csv")
    # The CSV holds the inputs as read: the same numbers.
    assert np.array_equal(np.column_stack([ref[c] for c in ("z", "psi_x", "psi_y")]), x)
    tau = rrs3.inverse_dynamics(model, x, xd, xdd, method=method, mode=mode)
    assert tau.shape == (n, 3) and tau.dtype == np.float64
    close(tau, np.column_stack([ref["tau1"], ref["tau2"], ref["tau3"]]))


def test_one_state_and_reactions_match_the_command_line(model):
    out = cli_json("dynamics", "--z", 0.9, "--psi-x", -10, "--psi-y", 15,
                   "--rates", "0.1,20,-10", "--accels", "0.5,-50,80")
    x = [0.9, np.radians(-10), np.radians(15)]
    xd = [0.1, np.radians(20), np.radians(-10)]
    xdd = [0.5, np.radians(-50), np.radians(80)]
    for method in ("virtual-work", "lagrange", "multibody"):
        tau = rrs3.inverse_dynamics(model, x, xd, xdd, method=method)
        assert tau.shape == (3,)
        close(tau, out["tau"][method])
    tau, forces = rrs3.inverse_dynamics(model, x, xd, xdd, reactions=True)
    assert forces.shape == (3, 3)
    close(forces, out["sphere_forces"])
    xs, xds, xdds = random_states(5, seed=9)
    tau, forces = rrs3.inverse_dynamics(model, xs, xds, xdds, method="lagrange", reactions=True)
    assert tau.shape == (5, 3) and forces.shape == (5, 3, 3)
    _, f2 = rrs3.inverse_dynamics(model, xs[2], xds[2], xdds[2], reactions=True)
    assert np.array_equal(forces[2], f2)


def test_methods_agree_and_batch_equals_single(model):
    x, xd, xdd = random_states(200, seed=21)
    vw = rrs3.inverse_dynamics(model, x, xd, xdd)
    lg = rrs3.inverse_dynamics(model, x, xd, xdd, method="lagrange")
    close(vw, lg, rtol=1e-9)
    for k in (0, 199):
        assert np.array_equal(rrs3.inverse_dynamics(model, x[k], xd[k], xdd[k]), vw[k])


def test_statics_are_the_gradient_of_the_potential(model):
    """At rest, tau is the generalized gravity load: virtual work of a small joint motion
    tau·dtheta = dV + external work, checked by central differences of V written here from
    SPEC §4.2 (no library code)."""
    m = model.with_(external_force=None)
    x0 = np.array([0.9, -0.1, 0.15])
    tau = rrs3.inverse_dynamics(m, x0, [0, 0, 0], [0, 0, 0])

    def potential(x):
        th, ph, _ = rrs3.ik(m, x, mode="ooo")
        g, l1 = m.gravity, m.lower_link_length
        v = 0.0
        for i in range(3):
            z_lower = -m.lower_link_com_distance * np.sin(th[i])
            z_upper = -l1 * np.sin(th[i]) - m.upper_link_com_distance * np.sin(ph[i])
            v += g * (m.lower_link_mass * z_lower + m.upper_link_mass * z_upper)
        w = np.cos(x[1]) * np.cos(x[2])  # z component of the platform's w axis
        v += g * m.platform_mass * (x[0] + m.platform_com_offset * w)
        v += g * m.payload_mass * (x[0] + m.payload_com_offset * w)
        return v, th

    h = 1e-6
    for j in range(3):
        dx = np.zeros(3)
        dx[j] = h
        (vp, tp), (vm, tm) = potential(x0 + dx), potential(x0 - dx)
        # tau · dtheta/dx_j = dV/dx_j (static balance along each task direction)
        lhs = tau @ ((tp - tm) / (2 * h))
        rhs = (vp - vm) / (2 * h)
        assert abs(lhs - rhs) <= 1e-6 * abs(rhs) + 1e-5


def test_the_gil_is_released_during_a_batch(model):
    """A second Python thread keeps running while a batch computes."""
    x, xd, xdd = random_states(200_000, seed=1)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)

    t = threading.Thread(target=count)
    t.start()
    try:
        before = len(ticks)
        rrs3.inverse_dynamics(model, x, xd, xdd)
        during = len(ticks) - before
    finally:
        done.set()
        t.join()
    assert during > 100


def test_method_and_mode_errors(model):
    with pytest.raises(ValueError, match="unknown method 'newton'"):
        rrs3.inverse_dynamics(model, [0.9, 0, 0], [0, 0, 0], [0, 0, 0], method="newton")
    with pytest.raises(ValueError, match="working mode"):
        rrs3.inverse_dynamics(model, [0.9, 0, 0], [0, 0, 0], [0, 0, 0], mode="oo")
    with pytest.raises(ValueError, match="x_ddot: shape"):
        rrs3.inverse_dynamics(model, [0.9, 0, 0], [0, 0, 0], np.zeros((2, 3)))
