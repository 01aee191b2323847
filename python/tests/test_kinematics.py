"""ik, fk and velocity against the command line's --json output; shapes, dtypes, errors."""

import numpy as np
import pytest

import rrs3
from conftest import RTOL, cli_json, close, random_states, run_cli

POSES_DEG = [(0.9, -10.0, 15.0), (0.85, 12.5, -7.25), (1.0, 0.0, 0.0), (0.8, 20.0, 18.0)]


def pose_x(pose):
    return np.array([pose["z"], pose["psi_x"], pose["psi_y"]])


@pytest.mark.parametrize("z,px,py", POSES_DEG)
def test_ik_all_modes_match_the_command_line(model, z, px, py):
    out = cli_json("ik", "--z", z, "--psi-x", px, "--psi-y", py)
    x = pose_x(out["pose"])
    theta, phi, ok = rrs3.ik(model, x)
    assert theta.shape == phi.shape == (8, 3) and ok.shape == (8,)
    assert theta.dtype == phi.dtype == np.float64 and ok.dtype == np.bool_
    assert ok.all()
    assert [s["mode"] for s in out["solutions"]] == list(rrs3.MODES)
    close(theta, [s["theta"] for s in out["solutions"]])
    close(phi, [s["phi"] for s in out["solutions"]])


@pytest.mark.parametrize("mode", ["ooo", "ioi", "iii"])
def test_ik_one_mode_matches_the_command_line(model, mode):
    out = cli_json("ik", "--z", 0.9, "--psi-x", -10, "--psi-y", 15, "--mode", mode)
    (sol,) = out["solutions"]
    theta, phi, ok = rrs3.ik(model, pose_x(out["pose"]), mode=mode)
    assert theta.shape == (3,) and ok.shape == () and bool(ok)
    close(theta, sol["theta"])
    close(phi, sol["phi"])


def test_ik_worked_example(model):
    theta, _, _ = rrs3.ik(model, [0.9, np.radians(-10), np.radians(15)], mode="ooo")
    np.testing.assert_allclose(np.degrees(theta), [-27.83, -32.40, -43.99], atol=0.01)


def test_ik_batch_equals_single_calls_and_marks_unreachable(model):
    x, _, _ = random_states(1500, seed=11)  # above the parallel threshold
    x[7] = [3.0, 0.0, 0.0]  # out of reach
    theta, phi, ok = rrs3.ik(model, x)
    assert theta.shape == (1500, 8, 3) and ok.shape == (1500, 8)
    assert not ok[7].any() and np.isnan(theta[7]).all() and np.isnan(phi[7]).all()
    assert ok[np.arange(1500) != 7].all()
    for k in (0, 6, 8, 1499):
        t1, p1, _ = rrs3.ik(model, x[k])
        assert np.array_equal(theta[k], t1) and np.array_equal(phi[k], p1)
    t_ooo, p_ooo, ok_ooo = rrs3.ik(model, x, mode="ooo")
    assert t_ooo.shape == (1500, 3) and ok_ooo.shape == (1500,) and not ok_ooo[7]
    assert np.array_equal(t_ooo[ok_ooo], theta[ok_ooo, 0])


def test_inputs_of_other_layouts_and_dtypes(model):
    x, _, _ = random_states(20, seed=3)
    ref = rrs3.ik(model, x, mode="ooo")[0]
    fortran = np.asfortranarray(x)
    strided = np.repeat(x, 2, axis=0)[::2]
    for other in (fortran, strided, x.tolist()):
        assert np.array_equal(rrs3.ik(model, other, mode="ooo")[0], ref)
    # Integers and float32 are converted.
    t32 = rrs3.ik(model, x.astype(np.float32), mode="ooo")[0]
    assert t32.dtype == np.float64
    close(t32, rrs3.ik(model, x.astype(np.float32).astype(np.float64), mode="ooo")[0])
    assert rrs3.ik(model, np.array([1, 0, 0]), mode="ooo")[2]


def test_shape_and_dtype_errors(model):
    with pytest.raises(ValueError, match=r"x: expected shape \(3,\) or \(N, 3\), got \(4,\)"):
        rrs3.ik(model, [0.9, 0, 0, 0])
    with pytest.raises(ValueError, match=r"got \(5, 2\)"):
        rrs3.ik(model, np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"got \(2, 2, 3\)"):
        rrs3.ik(model, np.zeros((2, 2, 3)))
    with pytest.raises(TypeError, match="complex128 is not a real number type"):
        rrs3.ik(model, np.zeros(3, dtype=complex))
    with pytest.raises(TypeError, match="x: cannot be read"):
        rrs3.ik(model, ["a", "b", "c"])
    with pytest.raises(ValueError, match="working mode 'oxo'"):
        rrs3.ik(model, [0.9, 0, 0], mode="oxo")
    with pytest.raises(ValueError, match="working mode 'oxo'"):
        rrs3.ik(model, np.zeros((600, 3)), mode="oxo")
    with pytest.raises(TypeError, match="mode: expected a str"):
        rrs3.ik(model, [0.9, 0, 0], mode=3)
    with pytest.raises(TypeError, match="mode: expected a str"):
        rrs3.ik(model, [0.9, 0, 0], mode=["ooo"])
    with pytest.raises(ValueError, match=r"theta: expected shape \(3,\)"):
        rrs3.fk(model, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="x_dot: shape"):
        rrs3.velocity(model, np.zeros((4, 3)) + [0.9, 0, 0], np.zeros((3, 3)))


@pytest.mark.parametrize("theta_deg", ["-27.83,-32.40,-43.99", "0,0,0", "-40,-20,-35"])
def test_fk_matches_the_command_line(model, theta_deg):
    out = cli_json("fk", "--theta", theta_deg)
    sols = rrs3.fk(model, np.array(out["theta"]))
    assert len(sols) == len(out["solutions"]) > 0
    for s, ref in zip(sols, out["solutions"]):
        p = ref["pose"]
        close(s.o7, [p["x"], p["y"], p["z"]], scale=1.0)
        close(s.psi, [p["psi_x"], p["psi_y"], p["psi_z"]], scale=1.0)
        close(s.x, [p["z"], p["psi_x"], p["psi_y"]], scale=1.0)
        close(s.phi, ref["phi"])
        assert s.residual == ref["residual"] and s.mode == ref["mode"]
        assert s.o7.shape == (3,) and s.o7.dtype == np.float64


def test_fk_inverts_ik(model):
    x = np.array([0.9, np.radians(-10), np.radians(15)])
    theta, phi, _ = rrs3.ik(model, x, mode="ooo")
    best = min(rrs3.fk(model, theta), key=lambda s: np.abs(s.x - x).max())
    close(best.x, x, rtol=1e-9, scale=1.0)
    assert best.mode == "ooo"


def test_fk_without_assembly_raises(model, tmp_path):
    # Short upper links and horizontal lower links: the spheres stay too far apart.
    short = model.with_(upper_link_length=0.5)
    (tmp_path / "short.toml").write_text(short.to_toml())
    p = run_cli("--model", tmp_path / "short.toml", "fk", "--theta", "0,0,0", check=False)
    assert p.returncode == 2 and "no real assembly mode" in p.stderr
    with pytest.raises(rrs3.UnreachableError, match="no real assembly mode") as e:
        rrs3.fk(short, [0.0, 0.0, 0.0])
    assert e.value.leg is None


def test_velocity_matches_the_command_line(model):
    for mode in ("ooo", "oio"):
        out = cli_json("velocity", "--z", 0.9, "--psi-x", -10, "--psi-y", 15,
                       "--rates", "0.1,20,-10", "--accels", "0.5,-50,80", "--mode", mode)
        v = rrs3.velocity(model, pose_x(out["pose"]), out["x_dot"], out["x_ddot"], mode=mode)
        for key in ("theta_dot", "theta_ddot", "phi_dot", "phi_ddot", "dependent_dot",
                    "dependent_ddot", "omega", "alpha"):
            got = getattr(v, key)
            assert got.shape == (3,) and got.dtype == np.float64
            close(got, out[key])
        close(v.serial_measure, out["singularity"]["serial"])
        close(v.parallel_measure, out["singularity"]["parallel"])


def test_velocity_batch_equals_single_calls(model):
    x, xd, xdd = random_states(700, seed=5)
    v = rrs3.velocity(model, x, xd, xdd)
    assert v.theta_dot.shape == (700, 3) and v.serial_measure.shape == (700,)
    for k in (0, 350, 699):
        one = rrs3.velocity(model, x[k], xd[k], xdd[k])
        assert np.array_equal(one.theta_ddot, v.theta_ddot[k])
        assert np.array_equal(one.alpha, v.alpha[k])
    # Without accelerations, theta_ddot is the second-order term alone (J_dot x_dot).
    v0 = rrs3.velocity(model, x[:3], xd[:3])
    assert np.array_equal(v0.theta_dot, v.theta_dot[:3])


def leg_distance(model, x, leg):
    """Distance (m) of sphere centre S_leg from the active axis in the leg plane, from the
    formulas of SPEC §2 written out here (independent of the library)."""
    z, px, py = x
    pz = np.arctan(-np.sin(px) * np.sin(py) / (np.cos(px) + np.cos(py)))
    X = lambda a: np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Y = lambda a: np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Z = lambda a: np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    R = X(px) @ Y(py) @ Z(pz)
    p, b = model.platform_radius, model.base_radius
    o7 = np.array([p * (R[0, 0] - R[1, 1]) / 2, -p * R[1, 0], z])
    a = 2 * np.pi / 3 * (leg - 1)
    s = o7 + R @ [p * np.cos(a), p * np.sin(a), 0]
    rho = np.cos(a) * s[0] + np.sin(a) * s[1] - b
    return np.hypot(rho, s[2])


def test_unreachable_error_carries_leg_and_shortfall(model):
    x = np.array([1.4, 0.3, 0.0])
    d = [leg_distance(model, x, i) for i in (1, 2, 3)]
    reach = model.lower_link_length + model.upper_link_length
    leg = 1 + int(np.argmax([di > reach for di in d]))  # the first leg out of reach
    with pytest.raises(rrs3.UnreachableError) as e:
        rrs3.velocity(model, x, [0, 0, 0])
    assert e.value.leg == leg and e.value.index is None
    assert abs(e.value.shortfall - (d[leg - 1] - reach)) < 1e-12
    p = run_cli("velocity", "--z", 1.4, "--psi-x", np.degrees(0.3), "--psi-y", 0,
                "--rates", "0,0,0", check=False)
    assert p.returncode == 2 and f"leg {leg} falls short" in p.stderr
    # In a batch the row is named.
    xs, xd, xdd = random_states(600, seed=2)
    xs[421] = x
    with pytest.raises(rrs3.UnreachableError, match="row 421") as e:
        rrs3.inverse_dynamics(model, xs, xd, xdd)
    assert e.value.index == 421 and e.value.leg == leg
    with pytest.raises(rrs3.UnreachableError) as e:
        rrs3.velocity(model, xs, xd, xdd)
    assert e.value.index == 421
    # A tilt with cos(psi_x) + cos(psi_y) <= 0 has no psi_z.
    with pytest.raises(rrs3.UnreachableError, match="tilt out of range"):
        rrs3.inverse_dynamics(model, [0.9, 3.0, 3.0], [0, 0, 0], [0, 0, 0])


def test_singularity_error_carries_kind_leg_and_measure(model):
    # psi = 0 and O7z = l1 + l2 with b = p: every leg exactly stretched.
    z = model.lower_link_length + model.upper_link_length
    p = run_cli("velocity", "--z", z, "--psi-x", 0, "--psi-y", 0, "--rates", "0.1,0,0",
                check=False)
    assert p.returncode == 2 and "serial (leg) singularity" in p.stderr
    with pytest.raises(rrs3.SingularityError, match="serial") as e:
        rrs3.velocity(model, [z, 0, 0], [0.1, 0, 0])
    assert e.value.singularity == "serial" and e.value.leg == 1
    assert 0 <= e.value.measure < 1e-9
    with pytest.raises(rrs3.SingularityError) as e:
        rrs3.inverse_dynamics(model, [[0.9, 0, 0], [z, 0, 0]], np.zeros((2, 3)), np.zeros((2, 3)))
    assert e.value.index == 1 and e.value.singularity == "serial"


def test_non_finite_input_is_a_value_error(model):
    with pytest.raises(ValueError, match="not a finite number") as e:
        rrs3.inverse_dynamics(model, [0.9, 0, 0], [np.nan, 0, 0], [0, 0, 0])
    assert not isinstance(e.value, (rrs3.UnreachableError, rrs3.SingularityError))
    _, _, ok = rrs3.ik(model, [np.nan, 0, 0])
    assert not ok.any()


def test_parallel_singularity_error(model):
    # A parallel singularity of mode ooo, found by a golden-section search of the parallel
    # measure along psi_x at this height (no tilt about y).
    x = [0.40468227, 0.3521731653082054, 0.0]
    assert rrs3.velocity(model, x, [0, 0, 0]).parallel_measure < 1e-12
    for method in ("lagrange", "multibody"):
        with pytest.raises(rrs3.SingularityError, match="parallel") as e:
            rrs3.inverse_dynamics(model, x, [0.1, 0, 0], [0, 0, 0], method=method)
        assert e.value.singularity == "parallel" and e.value.measure < 1e-12
        assert e.value.leg is None
