#!/usr/bin/env python3
"""Cross-check of rrs3 against MuJoCo (SPEC §5).

The mechanism is exported by `rrs3 export-mjcf` and loaded by the `mujoco` Python package;
everything MuJoCo computes below comes from its own model of the mechanism (its kinematic
tree, constraint Jacobian, mass matrix and bias forces), never from rrs3's analytic code.

Checks (each prints one line; the script exits non-zero if any fails):

(a) assembly: the exported keyframe, and the inverse-kinematics configuration of every random
    state of (b), close MuJoCo's `connect` constraints to <= 1e-9 m.
(b) inverse dynamics: for seeded random task states (x, x_dot, x_ddot), MuJoCo's torques agree
    with `rrs3 dynamics --method lagrange` to <= 1e-8 relative (max-norm over the three
    actuators, divided by the max-norm of rrs3's torques), and so do the virtual-work and
    multibody methods. MuJoCo's torques: qpos from `rrs3 ik`, then qvel and qacc from
    MuJoCo's own constraint Jacobian J (the efc_J rows of the connect constraints) and the
    prescribed task rates (Jdot qvel from MuJoCo's recursive accelerations, checked against a
    finite difference of J along qvel),
        J qvel = 0,  J qacc = -Jdot qvel,
    and the actuator torques tau and constraint forces lambda from the 12x12 linear system
        M qacc + c(q, qvel) = B^T tau + J^T lambda + J_O7^T F_ext.
    The off-axis moments of the leg links (chosen by the exporter) are scaled by 3 and the
    torques must not move (<= 1e-12 relative): the hinge dynamics see only the axial moment.
(c) forward simulation: MuJoCo's own integrator (RK4), driven open loop by rrs3's torques
    (`rrs3 dynamics` along the default trajectory of `rrs3 trajectory`) and the external force,
    must follow the trajectory: see the comment above WINDOW for the bounds and why.
(d) drives: the model with an [actuator] section without Coulomb friction (armature = N^2 J_m,
    damping = b): the torques of (b) and the windowed simulation of (c) at their tolerances.
(e) Coulomb friction (frictionloss = f_c), a soft constraint in MuJoCo: the torques where its
    rows follow Coulomb's law at the tolerance of (b), and the simulation within its own
    bound; see the comment above DRIVE for the bounds and why.

A JSON summary is written to out/mujoco_check.json (or --json PATH): the model checked (file
name and the fingerprint of its canonical TOML, which `rrs3 paper` compares with the model it
reports on), every check's figures, and the table the report shows. Run it through
scripts/mujoco_check.sh, which builds rrs3 and installs the pinned mujoco package
(scripts/requirements.txt) in .venv-mujoco; `bash scripts/mujoco_check.sh --model my.toml`
checks a model file instead of the embedded default.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

try:
    import mujoco
except ImportError:  # pragma: no cover - reported to the user
    sys.exit("mujoco_check: the 'mujoco' Python package is not installed (see scripts/requirements.txt)")

REPO = Path(__file__).resolve().parent.parent
SEED = 20261201
ASSEMBLY_TOL = 1e-9  # m, check (a)
TORQUE_REL_TOL = 1e-8  # check (b)
OFFAXIS_REL_TOL = 1e-12  # check (b), off-axis inertia of the leg links
JDOT_FD_TOL = 1e-8  # check (b), Jdot qvel against its 4th-order finite difference (step 1e-4)
# Check (b) compares MuJoCo with every inverse-dynamics method of `rrs3 dynamics`; the
# Lagrange one is the reference of the summary line.
METHODS = ("lagrange", "virtual-work", "multibody")
STATE_COLUMNS = ["z", "psi_x", "psi_y", "z_dot", "psi_x_dot", "psi_y_dot",
                 "z_ddot", "psi_x_ddot", "psi_y_ddot"]


class CheckFailed(Exception):
    """An rrs3 command failed or produced output the check cannot use."""


# --------------------------------------------------------------------------------------------
# rrs3 command line


class Rrs3:
    """Runs the rrs3 binary."""

    def __init__(self, binary: Path, model: Path | None):
        self.binary = binary
        self.model_args = ["--model", str(model)] if model else []

    def run(self, *args: str) -> str:
        cmd = [str(self.binary), *self.model_args, *args]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CheckFailed(f"`{' '.join(cmd)}` failed: {proc.stderr.strip()}")
        return proc.stdout

    def export_mjcf(self, path: Path) -> None:
        self.run("export-mjcf", "--out", str(path))

    def ik(self, x: np.ndarray, mode: str) -> dict:
        """Pose and joint angles (SI) of task pose x = (z, psi_x, psi_y) (m, rad) in `mode`."""
        out = self.run("ik", "--json", "--mode", mode, "--z", repr(float(x[0])),
                       "--psi-x", repr(math.degrees(x[1])), "--psi-y", repr(math.degrees(x[2])))
        v = json.loads(out)
        if len(v["solutions"]) != 1:
            raise CheckFailed(f"rrs3 ik: expected one solution of mode {mode}, got {len(v['solutions'])}")
        return {"pose": v["pose"], "theta": v["solutions"][0]["theta"],
                "phi": v["solutions"][0]["phi"]}

    def dynamics(self, states: np.ndarray, mode: str, method: str = "lagrange") -> np.ndarray:
        """Actuator torques (N m) of task states (rows of STATE_COLUMNS, SI)."""
        with tempfile.TemporaryDirectory() as tmp:
            src, dst = Path(tmp, "states.csv"), Path(tmp, "torques.csv")
            with open(src, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(STATE_COLUMNS)
                for s in states:
                    w.writerow([repr(float(v)) for v in s])
            self.run("dynamics", "--states", str(src), "--out", str(dst),
                     "--method", method, "--mode", mode)
            with open(dst, newline="") as f:
                rows = list(csv.DictReader(f))
        if len(rows) != len(states):
            raise CheckFailed(f"rrs3 dynamics: {len(rows)} rows out for {len(states)} in")
        tau = np.array([[float(r[f"tau{k}"]) for k in (1, 2, 3)] for r in rows])
        back = np.array([[float(r[c]) for c in STATE_COLUMNS] for r in rows])
        if np.max(np.abs(back - states)) > 1e-12 * (1 + np.max(np.abs(states))):
            raise CheckFailed("rrs3 dynamics: the output does not repeat the input states")
        return tau


# --------------------------------------------------------------------------------------------
# Rotations (SPEC §2.1, §3.3)


def rot_xyz(psi_x: float, psi_y: float, psi_z: float) -> np.ndarray:
    """R = X(psi_x) Y(psi_y) Z(psi_z)."""
    cx, sx = math.cos(psi_x), math.sin(psi_x)
    cy, sy = math.cos(psi_y), math.sin(psi_y)
    cz, sz = math.cos(psi_z), math.sin(psi_z)
    X = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return X @ Y @ Z


def euler_rate_map(psi_x: float, psi_y: float) -> np.ndarray:
    """E with omega_world = E (psi_x_dot, psi_y_dot, psi_z_dot) for R = X Y Z (SPEC §3.3)."""
    cx, sx = math.cos(psi_x), math.sin(psi_x)
    cy, sy = math.cos(psi_y), math.sin(psi_y)
    return np.array([[1.0, 0.0, sy], [0.0, cx, -sx * cy], [0.0, sx, cx * cy]])


def euler_rate_map_dot_times(psi_x: float, psi_y: float, rate: np.ndarray) -> np.ndarray:
    """Edot psi_dot: the time derivative of E along psi_dot = rate, applied to rate."""
    cx, sx = math.cos(psi_x), math.sin(psi_x)
    cy, sy = math.cos(psi_y), math.sin(psi_y)
    xd, yd, zd = rate
    return np.array([
        cy * yd * zd,
        -sx * xd * yd - (cx * cy * xd - sx * sy * yd) * zd,
        cx * xd * yd + (-sx * cy * xd - cx * sy * yd) * zd,
    ])


def quat_of(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(-1))
    return q


def mat_of(q: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    return R.reshape(3, 3)


def psi_of(R: np.ndarray) -> tuple[float, float, float]:
    """(psi_x, psi_y, psi_z) of R = X Y Z, psi_y in [-90, 90] deg."""
    return (math.atan2(-R[1, 2], R[2, 2]), math.asin(max(-1.0, min(1.0, R[0, 2]))),
            math.atan2(-R[0, 1], R[0, 0]))


# --------------------------------------------------------------------------------------------
# The exported mechanism in MuJoCo


class Mechanism:
    """The exported MJCF model with the index bookkeeping of its joints, sites and rows."""

    def __init__(self, path: Path):
        self.path = path
        self.m = mujoco.MjModel.from_xml_path(str(path))
        self.d = mujoco.MjData(self.m)
        m = self.m
        if (m.nq, m.nv, m.nu, m.neq) != (13, 12, 3, 3):
            raise CheckFailed(f"{path}: expected nq, nv, nu, neq = 13, 12, 3, 3; got "
                              f"{m.nq}, {m.nv}, {m.nu}, {m.neq}")
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        self.theta_q = [m.jnt_qposadr[jid(f"theta_{i}")] for i in (1, 2, 3)]
        self.elbow_q = [m.jnt_qposadr[jid(f"elbow_{i}")] for i in (1, 2, 3)]
        self.theta_v = [m.jnt_dofadr[jid(f"theta_{i}")] for i in (1, 2, 3)]
        free = jid("platform")
        self.free_q, self.free_v = m.jnt_qposadr[free], m.jnt_dofadr[free]
        self.platform = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
        self.leg_lower = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"lower_link_{i}") for i in (1, 2, 3)]
        self.leg_upper = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"upper_link_{i}") for i in (1, 2, 3)]
        sid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n)
        self.site_leg = [sid(f"sphere_leg_{i}") for i in (1, 2, 3)]
        self.site_platform = [sid(f"sphere_platform_{i}") for i in (1, 2, 3)]
        self.site_o7 = sid("o7")
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "external_force")
        if nid < 0:
            raise CheckFailed(f"{path}: no <numeric name=\"external_force\">")
        adr = m.numeric_adr[nid]
        self.force = np.array(m.numeric_data[adr:adr + 3], dtype=float)

    # -- state ---------------------------------------------------------------------------

    def qpos_from_ik(self, ik: dict) -> np.ndarray:
        """MuJoCo qpos of an rrs3 IK solution: hinge theta_i = theta_i, hinge elbow_i =
        phi_i - theta_i, free joint = (O7, quaternion of R(psi))."""
        q = np.zeros(self.m.nq)
        for i in range(3):
            q[self.theta_q[i]] = ik["theta"][i]
            q[self.elbow_q[i]] = ik["phi"][i] - ik["theta"][i]
        p = ik["pose"]
        q[self.free_q:self.free_q + 3] = (p["x"], p["y"], p["z"])
        q[self.free_q + 3:self.free_q + 7] = quat_of(rot_xyz(p["psi_x"], p["psi_y"], p["psi_z"]))
        return q

    def forward(self, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        d = self.d
        d.qpos[:] = qpos
        d.qvel[:] = 0.0 if qvel is None else qvel
        d.ctrl[:] = 0.0
        d.xfrc_applied[:] = 0.0
        d.qfrc_applied[:] = 0.0
        mujoco.mj_forward(self.m, d)

    def eq_rows(self) -> np.ndarray:
        d = self.d
        rows = np.nonzero(d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
        if len(rows) != 9:
            raise CheckFailed(f"expected 9 equality constraint rows, found {len(rows)}")
        return rows

    def constraint_residual(self) -> float:
        """Largest |leg-side sphere centre - platform-side sphere centre| (m), from site positions."""
        d = self.d
        return max(float(np.linalg.norm(d.site_xpos[a] - d.site_xpos[b]))
                   for a, b in zip(self.site_leg, self.site_platform))

    def constraint_jacobian(self) -> np.ndarray:
        """MuJoCo's dense Jacobian of the 9 connect constraint rows (efc_J)."""
        rows = self.eq_rows()
        J = np.array(self.d.efc_J[:self.d.nefc * self.m.nv]).reshape(self.d.nefc, self.m.nv)
        return J[rows]

    def constraint_jdot_qvel(self) -> np.ndarray:
        """Jdot qvel of the connect rows: the relative acceleration of the two sites of each
        sphere joint at zero qacc, from MuJoCo's recursive accelerations (mj_rnePostConstraint
        with qacc = 0; gravity's uniform offset cancels in the difference). Requires forward()."""
        m, d = self.m, self.d
        saved = d.qacc.copy()
        d.qacc[:] = 0.0
        mujoco.mj_rnePostConstraint(m, d)
        out = np.zeros(9)
        acc = np.zeros(6)
        for i in range(3):
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, self.site_leg[i], acc, 0)
            a1 = acc[3:].copy()
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, self.site_platform[i], acc, 0)
            out[3 * i:3 * i + 3] = a1 - acc[3:]
        d.qacc[:] = saved
        return out

    def constraint_jdot_qvel_fd(self, qpos: np.ndarray, qvel: np.ndarray, eps: float = 1e-4) -> np.ndarray:
        """The same by a 4th-order central difference of J(q + s qvel) qvel in s."""
        vals = {}
        for k in (-2, -1, 1, 2):
            q = qpos.copy()
            mujoco.mj_integratePos(self.m, q, qvel, k * eps)
            self.forward(q)
            vals[k] = self.constraint_jacobian() @ qvel
        self.forward(qpos, qvel)
        return (vals[-2] - 8 * vals[-1] + 8 * vals[1] - vals[2]) / (12 * eps)

    def task_rates(self, qvel: np.ndarray) -> np.ndarray:
        """(O7z_dot, psi_x_dot, psi_y_dot, psi_z_dot) of a qvel at the current qpos."""
        d, v0 = self.d, self.free_v
        R = mat_of(d.qpos[self.free_q + 3:self.free_q + 7])
        px, py, _ = psi_of(R)
        psi_dot = np.linalg.solve(euler_rate_map(px, py), R @ qvel[v0 + 3:v0 + 6])
        return np.concatenate([[qvel[v0 + 2]], psi_dot])

    def solve_qvel(self, qpos: np.ndarray, x_dot: np.ndarray) -> tuple[np.ndarray, float]:
        """qvel with J qvel = 0 and the prescribed (O7z_dot, psi_x_dot, psi_y_dot); also psi_z_dot.

        Unknowns (qvel, psi_z_dot), 13 equations: the 9 constraint rows, O7z_dot = qvel_z of the
        free joint (world frame), and R omega_local = E(psi) psi_dot (SPEC §3.3; MuJoCo's free
        joint angular velocity is in the body frame)."""
        self.forward(qpos)
        nv, v0 = self.m.nv, self.free_v
        R = mat_of(qpos[self.free_q + 3:self.free_q + 7])
        px, py, _ = psi_of(R)
        E = euler_rate_map(px, py)
        A = np.zeros((13, 13))
        rhs = np.zeros(13)
        A[:9, :nv] = self.constraint_jacobian()
        A[9, v0 + 2] = 1.0
        rhs[9] = x_dot[0]
        A[10:13, v0 + 3:v0 + 6] = R
        A[10:13, 12] = -E[:, 2]
        rhs[10:13] = E[:, :2] @ x_dot[1:3]
        u = np.linalg.solve(A, rhs)
        return u[:nv], u[12]

    def solve_qacc(self, qpos: np.ndarray, qvel: np.ndarray, psi_z_dot: float,
                   x_dot: np.ndarray, x_ddot: np.ndarray) -> np.ndarray:
        """qacc with J qacc = -Jdot qvel and the prescribed task accelerations.

        omega_world = E psi_dot, so omega_world_dot = E psi_ddot + Edot psi_dot, and the free
        joint's qacc (angular part) is d/dt omega_local = R^T omega_world_dot."""
        self.forward(qpos, qvel)
        nv, v0 = self.m.nv, self.free_v
        R = mat_of(qpos[self.free_q + 3:self.free_q + 7])
        px, py, _ = psi_of(R)
        E = euler_rate_map(px, py)
        psi_dot = np.array([x_dot[1], x_dot[2], psi_z_dot])
        A = np.zeros((13, 13))
        rhs = np.zeros(13)
        A[:9, :nv] = self.constraint_jacobian()
        rhs[:9] = -self.constraint_jdot_qvel()
        A[9, v0 + 2] = 1.0
        rhs[9] = x_ddot[0]
        A[10:13, v0 + 3:v0 + 6] = R
        A[10:13, 12] = -E[:, 2]
        rhs[10:13] = E[:, :2] @ x_ddot[1:3] + euler_rate_map_dot_times(px, py, psi_dot)
        return np.linalg.solve(A, rhs)[:nv]

    def actuator_matrix(self) -> np.ndarray:
        """B^T (nv x nu): qfrc_actuator = B^T ctrl, from MuJoCo's actuator moments."""
        m, d = self.m, self.d
        dense = np.zeros((m.nu, m.nv))
        mujoco.mju_sparse2dense(dense, d.actuator_moment, d.moment_rownnz, d.moment_rowadr,
                                d.moment_colind)
        # Motors: actuator force = gain * ctrl with gain 1.
        return dense.T * m.actuator_gainprm[:, 0]

    def inverse_dynamics(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                         friction: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Actuator torques tau (N m) and connect forces lambda (N) that produce qacc:
        (M + armature) qacc + c = B^T tau + J^T lambda + J_O7^T F_ext + qfrc_passive
        (+ friction, a joint-space friction-loss force) (12 x 12 solve)."""
        m, d = self.m, self.d
        self.forward(qpos, qvel)
        J = self.constraint_jacobian()
        Bt = self.actuator_matrix()
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, None, d.xpos[self.platform], self.platform)
        passive = d.qfrc_passive.copy()  # joint damping -b qvel (drives), else 0
        d.qacc[:] = qacc
        lhs = np.zeros(m.nv)
        mujoco.mj_rne(m, d, 1, lhs)  # M qacc + c(q, qvel), gravity included
        # The armature (reflected rotor inertia) is in MuJoCo's joint-space inertia qM but not
        # in the bodies mj_rne sums over: armature * qacc (zero without drives).
        lhs = lhs + m.dof_armature * qacc
        rhs = lhs - jacp.T @ self.force - passive
        if friction is not None:
            rhs = rhs - friction
        A = np.hstack([Bt, J.T])
        sol = np.linalg.solve(A, rhs)
        return sol[:3], sol[3:]

    def friction_loss(self, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's friction-loss forces (its DOF friction constraint rows, solved by its own
        constraint solver in mj_forward) at (qpos, qvel) under actuator torques ctrl and the
        external force: the joint-space force J_fr^T f (nv) and the row forces f, one per
        actuated hinge in theta order."""
        m, d = self.m, self.d
        self.forward(qpos, qvel)
        d.ctrl[:] = ctrl
        self.apply_external_force()
        mujoco.mj_forward(m, d)
        rows = np.nonzero(d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)[0]
        J = np.array(d.efc_J[:d.nefc * m.nv]).reshape(d.nefc, m.nv)[rows]
        f = np.array(d.efc_force[rows])
        order = [int(np.argmax(np.abs(J[k]))) for k in range(len(rows))]
        f_by_dof = {dof: f[k] for k, dof in enumerate(order)}
        f_theta = np.array([f_by_dof.get(v, 0.0) for v in self.theta_v])
        return J.T @ f, f_theta

    def torques_for_task_state(self, ik: dict, state: np.ndarray) -> tuple[np.ndarray, dict]:
        qpos = self.qpos_from_ik(ik)
        qvel, psi_z_dot = self.solve_qvel(qpos, state[3:6])
        qacc = self.solve_qacc(qpos, qvel, psi_z_dot, state[3:6], state[6:9])
        tau, lam = self.inverse_dynamics(qpos, qvel, qacc)
        return tau, {"qpos": qpos, "qvel": qvel, "qacc": qacc}

    def apply_external_force(self) -> None:
        """xfrc_applied of the platform: F at O7 = F at the body's centre of mass plus the
        moment (O7 - COM) x F (MuJoCo applies xfrc_applied at xipos)."""
        d = self.d
        d.xfrc_applied[self.platform, :3] = self.force
        d.xfrc_applied[self.platform, 3:] = np.cross(d.xpos[self.platform] - d.xipos[self.platform], self.force)


# --------------------------------------------------------------------------------------------
# Checks


def random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    """Task states (STATE_COLUMNS) spread over the working region of the default machine."""
    s = np.zeros((n, 9))
    s[:, 0] = rng.uniform(0.75, 1.05, n)
    s[:, 1:3] = rng.uniform(-0.35, 0.35, (n, 2))
    s[:, 3] = rng.uniform(-0.5, 0.5, n)
    s[:, 4:6] = rng.uniform(-1.5, 1.5, (n, 2))
    s[:, 6] = rng.uniform(-3.0, 3.0, n)
    s[:, 7:9] = rng.uniform(-8.0, 8.0, (n, 2))
    return s


def check_assembly(mech: Mechanism) -> dict:
    m, d = mech.m, mech.d
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "ik_pose")
    if key < 0:
        raise CheckFailed("the exported model has no keyframe 'ik_pose'")
    mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    rows = mech.eq_rows()
    efc = float(np.max(np.abs(d.efc_pos[rows])))
    sites = mech.constraint_residual()
    total_mass = float(np.sum(m.body_mass))
    return {"keyframe_efc_pos_max_m": efc, "keyframe_site_gap_max_m": sites,
            "total_mass_kg": total_mass, "passed": max(efc, sites) <= ASSEMBLY_TOL}


def check_torques(mech: Mechanism, rrs3: Rrs3, rng: np.random.Generator, n: int) -> dict:
    """Check (b)."""
    modes = ["ooo"] * (n - n // 4) + [str(rng.choice(["ooi", "oio", "ioo", "iii"])) for _ in range(n // 4)]
    rows = []
    for mode in modes:
        for _ in range(100):
            s = random_states(rng, 1)[0]
            try:
                ik = rrs3.ik(s[:3], mode)
            except CheckFailed as e:
                if "unreachable" in str(e):
                    continue  # out of reach: draw again
                raise
            rows.append((mode, s, ik))
            break
        else:
            raise CheckFailed(f"no reachable random pose in mode {mode} after 100 draws")
    worst_gap = 0.0
    worst_jdot = 0.0
    worst_offaxis = 0.0
    per_mode = {}
    per_method = {m: 0.0 for m in METHODS}
    for mode in sorted(set(r[0] for r in rows)):
        sel = [r for r in rows if r[0] == mode]
        states = np.array([r[1] for r in sel])
        ours = {m: rrs3.dynamics(states, mode, m) for m in METHODS}
        for k, (_, s, ik) in enumerate(sel):
            tau_mj, st = mech.torques_for_task_state(ik, s)
            mech.forward(st["qpos"])
            worst_gap = max(worst_gap, mech.constraint_residual())
            for method, tau in ours.items():
                rel = float(np.max(np.abs(tau_mj - tau[k])) / np.max(np.abs(tau[k])))
                per_method[method] = max(per_method[method], rel)
                if method == "lagrange":
                    per_mode[mode] = max(per_mode.get(mode, 0.0), rel)
    # Jdot qvel by MuJoCo's recursive accelerations against a finite difference, and the
    # independence of the torques from the leg links' off-axis moments, on a few states.
    inertia = mech.m.body_inertia.copy()
    for mode, s, ik in rows[:5]:
        qpos = mech.qpos_from_ik(ik)
        qvel, _ = mech.solve_qvel(qpos, s[3:6])
        mech.forward(qpos, qvel)
        exact = mech.constraint_jdot_qvel()
        fd = mech.constraint_jdot_qvel_fd(qpos, qvel)
        worst_jdot = max(worst_jdot, float(np.max(np.abs(exact - fd)) / max(np.max(np.abs(exact)), 1e-300)))
        t0, _ = mech.torques_for_task_state(ik, s)
        for b in mech.leg_lower + mech.leg_upper:
            mech.m.body_inertia[b, 0] *= 3.0
            mech.m.body_inertia[b, 2] *= 3.0
        t1, _ = mech.torques_for_task_state(ik, s)
        mech.m.body_inertia[:] = inertia
        worst_offaxis = max(worst_offaxis, float(np.max(np.abs(t1 - t0)) / np.max(np.abs(t0))))
    return {"states": len(rows), "modes": sorted(per_mode),
            "torque_rel_err_max": per_method["lagrange"], "torque_rel_err_by_mode": per_mode,
            "torque_rel_err_by_method": per_method,
            "ik_assembly_gap_max_m": worst_gap,
            "jdot_qvel_vs_finite_difference_rel": worst_jdot,
            "offaxis_inertia_effect_rel": worst_offaxis,
            "passed": (max(per_method.values()) <= TORQUE_REL_TOL and worst_gap <= ASSEMBLY_TOL
                       and worst_offaxis <= OFFAXIS_REL_TOL and worst_jdot <= JDOT_FD_TOL)}


# --------------------------------------------------------------------------------------------
# Check (c): forward simulation
#
# Why a bound, and which. MuJoCo's connect constraints are soft. On the constraint rows its
# solver imposes
#     J qacc = aref - R f,   aref = -b J qvel - k r,   R = (1 - d)/d * diag(J M^-1 J^T),
#     b = 2/(dmax tc),   k = d/(dmax^2 tc^2 zeta^2)
# (solref = (tc, zeta), solimp impedance d), so the loops stay open by r ~ R f / k: first order
# in eps = (1 - d) tc^2, about 1e-8 m at the stiffest settings MuJoCo accepts (d = 0.9999,
# tc = 2h at time step h; the largest gap is measured and reported). That opening moves the
# platform, and the open-loop mechanism driven by prescribed torques is unstable: a saddle
# whose fastest mode grows like exp(lambda t), lambda up to about 15 /s on the default machine
# (measured here from MuJoCo's own linearization, mjd_transitionFD, at every window start).
# An uninterrupted open-loop run therefore drifts away from any trajectory whatever the
# accuracy of the torques; its drift is reported (the time until it exceeds 1e-6 and 1e-3),
# not bounded. The check itself:
#
#   * restarts the simulation from the reference state every WINDOW seconds (qpos from
#     rrs3 ik, qvel from MuJoCo's constraint Jacobian as in (b)); the growth within a window is
#     at most exp(lambda WINDOW), about 20 for lambda = 15 /s;
#   * runs it twice, at (h, tc = 2h) and (h/2, tc = h): eps falls 4-fold, and so must the
#     deviation (ratio within RATIO_RANGE), which shows that the deviation is MuJoCo's
#     constraint softness and not a difference between the two models;
#   * removes the first-order term (Richardson): e_rigid = (4 e(h/2) - e(h)) / 3 is the
#     deviation a rigid-loop MuJoCo would show; it must be <= RIGID_TOL = 1e-8 (m and rad).
#     A relative torque error delta would add about delta |x_ddot| WINDOW^2 / 2 ~ 0.1 delta
#     to it (|x_ddot| of a few rad/s^2 to 10), so RIGID_TOL detects torque errors of ~1e-7;
#   * bounds the raw deviation at (h/2, tc = h) by RAW_TOL = 1e-6 (m and rad): the softness
#     floor r/p ~ 1e-8 rad amplified by exp(lambda WINDOW) ~ 20, with a margin of about 5.

WINDOW = 0.2  # s
RAW_TOL = 1e-6  # m, rad
RIGID_TOL = 1e-8  # m, rad
RATIO_RANGE = (3.0, 5.5)
SIM_TIMESTEP = 1e-3  # s, the coarse step h (or the largest step <= it that divides the samples)
INTERPOLATION_TOL = 1e-8  # max |error| of x, x_dot, x_ddot (SI) at doubled sample spacing
OPEN_LOOP_STOP = 1e-2  # m or rad: the uninterrupted run stops when it has drifted this far


def hermite5(t: np.ndarray, times: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Quintic Hermite interpolation of task states (x, x_dot, x_ddot) sampled at `times`:
    on each interval the unique quintic matching x, x_dot, x_ddot at both ends, evaluated with
    its own first and second derivatives (so the interpolated states are consistent)."""
    t = np.asarray(t, dtype=float)
    j = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    D = (times[j + 1] - times[j])[:, None]
    s = (t[:, None] - times[j][:, None]) / D
    p0, v0, a0 = states[j, 0:3], states[j, 3:6], states[j, 6:9]
    p1, v1, a1 = states[j + 1, 0:3], states[j + 1, 3:6], states[j + 1, 6:9]
    s2, s3, s4, s5 = s**2, s**3, s**4, s**5
    # Basis: x(s) = h0 p0 + D h1 v0 + D^2 h2 a0 + (1 - h0) p1 + D h4 v1 + D^2 h5 a1.
    h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    h1 = s - 6 * s3 + 8 * s4 - 3 * s5
    h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    h4 = -4 * s3 + 7 * s4 - 3 * s5
    h5 = 0.5 * s3 - s4 + 0.5 * s5
    # First and second derivatives of the basis in s.
    d0, e0 = -30 * s2 + 60 * s3 - 30 * s4, -60 * s + 180 * s2 - 120 * s3
    d1, e1 = 1 - 18 * s2 + 32 * s3 - 15 * s4, -36 * s + 96 * s2 - 60 * s3
    d2, e2 = s - 4.5 * s2 + 6 * s3 - 2.5 * s4, 1 - 9 * s + 18 * s2 - 10 * s3
    d4, e4 = -12 * s2 + 28 * s3 - 15 * s4, -24 * s + 84 * s2 - 60 * s3
    d5, e5 = 1.5 * s2 - 4 * s3 + 2.5 * s4, 3 * s - 12 * s2 + 10 * s3
    x = h0 * p0 + D * h1 * v0 + D**2 * h2 * a0 + (1 - h0) * p1 + D * h4 * v1 + D**2 * h5 * a1
    xd = d0 * (p0 - p1) / D + d1 * v0 + D * d2 * a0 + d4 * v1 + D * d5 * a1
    xdd = e0 * (p0 - p1) / D**2 + e1 * v0 / D + e2 * a0 + e4 * v1 / D + e5 * a1
    return np.hstack([x, xd, xdd])


class Trajectory:
    """A reference task trajectory sampled at `times` (from 0 to duration) as rows of
    STATE_COLUMNS, interpolated by hermite5, with the working mode of the legs and, if the
    source has them, rrs3's torques at the samples."""

    def __init__(self, name: str, mode: str, times: np.ndarray, states: np.ndarray,
                 torques: np.ndarray | None = None):
        self.name, self.mode = name, mode
        self.times, self.samples, self.torques = times - times[0], states, torques
        self.duration = float(self.times[-1])

    def states(self, t: np.ndarray) -> np.ndarray:
        return hermite5(t, self.times, self.samples)

    def timestep(self) -> float:
        """The coarse step h: for uniform samples the largest step <= SIM_TIMESTEP that divides
        the sample spacing (RK4 steps then never straddle a sample, where the interpolant's
        third derivative may jump), else SIM_TIMESTEP."""
        dt = np.diff(self.times)
        if np.max(dt) - np.min(dt) > 1e-9 * np.max(dt):
            return SIM_TIMESTEP
        return float(dt[0] / math.ceil(dt[0] / SIM_TIMESTEP - 1e-9))


def trajectory_from_rrs3(rrs3: Rrs3, workdir: Path) -> Trajectory:
    """The default trajectory written by `rrs3 trajectory --out DIR` (trajectory.csv: columns t
    and STATE_COLUMNS, SI, and tau1_virtual_work..tau3_virtual_work)."""
    out = workdir / "trajectory"
    rrs3.run("trajectory", "--out", str(out))
    needed = ["t"] + STATE_COLUMNS
    candidates = [out / "trajectory.csv"] + sorted(p for p in out.rglob("*.csv") if p.name != "trajectory.csv")
    for path in (p for p in candidates if p.exists()):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        if len(rows) > 1 and all(c in rows[0] for c in needed):
            times = np.array([float(r["t"]) for r in rows])
            states = np.array([[float(r[c]) for c in STATE_COLUMNS] for r in rows])
            torques = None
            for suffix in ("virtual_work", "vw"):
                tcols = [f"tau{k}_{suffix}" for k in (1, 2, 3)]
                if all(c in rows[0] for c in tcols):
                    torques = np.array([[float(r[c]) for c in tcols] for r in rows])
                    break
            # The default trajectory is in mode ooo (the file has no mode column).
            mode = rows[0].get("mode") or "ooo"
            return Trajectory(f"rrs3 trajectory ({path.name}, {len(rows)} samples)", mode,
                              times, states, torques)
    raise CheckFailed(f"rrs3 trajectory: no CSV in {out} with the columns {','.join(needed)}")


def task_of(mech: Mechanism) -> np.ndarray:
    """(O7z, psi_x, psi_y) of MuJoCo's current state."""
    q = mech.d.qpos
    px, py, _ = psi_of(mat_of(q[mech.free_q + 3:mech.free_q + 7]))
    return np.array([q[mech.free_q + 2], px, py])


def growth_rate(mech: Mechanism) -> float:
    """Largest real part (1/s) of the eigenvalues of MuJoCo's linearized dynamics at the current
    state and controls (mjd_transitionFD of one semi-implicit Euler step: ln|mu| / h)."""
    m, d = mech.m, mech.d
    integrator = m.opt.integrator
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    try:
        A = np.zeros((2 * m.nv, 2 * m.nv))
        mujoco.mjd_transitionFD(m, d, 1e-7, 1, A, None, None, None)
    finally:
        m.opt.integrator = integrator
    return float(np.max(np.log(np.abs(np.linalg.eigvals(A)))) / m.opt.timestep)


def simulate(mech: Mechanism, rrs3: Rrs3, traj: Trajectory, tau_grid: np.ndarray, h: float,
             window: float | None, rates: list | None = None) -> dict:
    """MuJoCo's mj_step (RK4, step h, connect solref tc = 2h) driven by tau_grid (rrs3 torques at
    t = k h/2, the RK4 stage times) and the external force at O7, restarted from the reference
    state every `window` seconds (None: never; the run then stops once it has drifted
    OPEN_LOOP_STOP away). Returns the task deviation after every step and the largest loop gap."""
    m, d = mech.m, mech.d
    m.opt.timestep = h
    m.eq_solref[:, 0] = 2 * h
    n = int(round(traj.duration / h))
    per_window = n if window is None else max(1, int(round(window / h)))

    def control(m_, d_):
        k = int(round(d_.time / (0.5 * h)))
        d_.ctrl[:] = tau_grid[min(k, len(tau_grid) - 1)]
        mech.apply_external_force()

    ref = traj.states(np.arange(n + 1) * h)
    dev = np.full((n + 1, 3), np.nan)
    dev[0] = 0.0
    gap = 0.0
    mujoco.set_mjcb_control(control)
    try:
        for k in range(n):
            if k % per_window == 0:
                qpos = mech.qpos_from_ik(rrs3.ik(ref[k, :3], traj.mode))
                qvel, _ = mech.solve_qvel(qpos, ref[k, 3:6])
                mujoco.mj_resetData(m, d)
                d.qpos[:], d.qvel[:], d.time = qpos, qvel, k * h
                if rates is not None:
                    mujoco.mj_forward(m, d)
                    rates.append(growth_rate(mech))
            mujoco.mj_step(m, d)
            dev[k + 1] = task_of(mech) - ref[k + 1, :3]
            gap = max(gap, mech.constraint_residual())
            if window is None and not np.max(np.abs(dev[k + 1])) < OPEN_LOOP_STOP:
                break
    finally:
        mujoco.set_mjcb_control(None)
    return {"times": np.arange(n + 1) * h, "deviation": dev, "gap": gap}


def check_simulation(mech: Mechanism, rrs3: Rrs3, traj: Trajectory, full_run: bool = True) -> dict:
    """Check (c) (and, for the drives, (d); without the uninterrupted run if not full_run)."""
    h1 = traj.timestep()
    h2 = h1 / 2
    n2 = int(round(traj.duration / h2))
    # rrs3 torques on the stage grid of the finer run (t = k h2/2); the coarse run takes every
    # other one.
    tau_fine = rrs3.dynamics(traj.states(np.arange(2 * n2 + 1) * (0.5 * h2)), traj.mode)
    info = {"trajectory": traj.name, "duration_s": traj.duration, "mode": traj.mode,
            "window_s": WINDOW, "timesteps_s": [h1, h2],
            "solref_timeconst_s": [2 * h1, 2 * h2],
            "solimp_impedance": float(mech.m.eq_solimp[0, 0])}
    if traj.torques is not None:
        # The trajectory's own torques (virtual work) against rrs3 dynamics (Lagrange) at the
        # samples: a look at the driving torques, not a MuJoCo check.
        lag = rrs3.dynamics(traj.samples, traj.mode)
        info["trajectory_torques_vs_dynamics_rel"] = float(
            np.max(np.abs(lag - traj.torques)) / np.max(np.abs(lag)))
    # The interpolant between samples: rebuilt from every other sample, it must reproduce the
    # samples in between (error O(dt^6) in x, O(dt^4) in x_ddot).
    if len(traj.times) >= 5:
        half = hermite5(traj.times[1:-1:2], traj.times[::2], traj.samples[::2])
        err = float(np.max(np.abs(half - traj.samples[1:-1:2])))
        info["interpolation_error_max"] = err
    else:
        err = 0.0
    rates = []
    coarse = simulate(mech, rrs3, traj, tau_fine[::2], h1, WINDOW, rates)
    fine = simulate(mech, rrs3, traj, tau_fine, h2, WINDOW)
    e1 = coarse["deviation"]
    e2 = fine["deviation"][::2][:len(e1)]
    rigid = (4 * e2 - e1) / 3
    coarse_max = np.max(np.abs(e1), axis=0)
    fine_max = np.max(np.abs(e2), axis=0)
    rigid_max = np.max(np.abs(rigid), axis=0)
    ratio = float(np.max(coarse_max) / np.max(fine_max))
    # The uninterrupted open-loop run.
    if full_run:
        full = simulate(mech, rrs3, traj, tau_fine, h2, None)
        drift = np.max(np.abs(full["deviation"]), axis=1)
        t_full = full["times"]

    def first_time_over(level):
        if not full_run:
            return None
        over = np.nonzero(~(drift <= level))[0]
        return float(t_full[over[0]]) if len(over) else None
    mech.m.opt.timestep = h1
    mech.m.eq_solref[:, 0] = 2 * h1
    names = ["z_m", "psi_x_rad", "psi_y_rad"]
    info.update({
        "windowed_deviation_max_h": dict(zip(names, map(float, coarse_max))),
        "windowed_deviation_max_h_half": dict(zip(names, map(float, fine_max))),
        "softness_ratio": ratio,
        "rigid_limit_deviation_max": dict(zip(names, map(float, rigid_max))),
        "loop_gap_max_m": [coarse["gap"], fine["gap"]],
        "growth_rate_max_per_s": max(rates),
        "open_loop_time_to_1e-6_s": first_time_over(1e-6),
        "open_loop_time_to_1e-3_s": first_time_over(1e-3),
        "raw_tol": RAW_TOL, "rigid_limit_tol": RIGID_TOL, "ratio_range": list(RATIO_RANGE),
    })
    info["passed"] = bool(np.max(fine_max) <= RAW_TOL and np.max(rigid_max) <= RIGID_TOL
                          and RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1]
                          and err <= INTERPOLATION_TOL)
    return info


# --------------------------------------------------------------------------------------------
# Checks (d) and (e): the drives
#
# The model checked is given the drive DRIVE in an [actuator] section (or keeps its own, with
# DRIVE's f_c if its own is 0), and rrs3 export-mjcf writes it on the actuated hinges theta_i
# as armature = N^2 J_m, damping = b and frictionloss = f_c. Two variants are checked: without
# Coulomb friction (f_c = 0) and with it.
#
# (d) armature and damping are exact in MuJoCo (armature enters its joint-space inertia qM --
#     not the bodies mj_rne sums over, so the inverse dynamics adds armature * qacc -- and
#     damping its passive force -b qvel), so the torques of (b) and the windowed simulation of
#     (c) must agree at the same tolerances: TORQUE_REL_TOL, RAW_TOL, RIGID_TOL, RATIO_RANGE.
#     The simulation covers the first DRIVE_DURATION seconds of the trajectory (two stops at
#     rest included) to keep the run time modest.
# (e) Coulomb friction. MuJoCo's frictionloss is a soft constraint row per hinge, solved with
#     the connect rows: its force f is bounded by |f| <= f_c and otherwise drives the hinge's
#     acceleration towards aref = -b_f qvel, with b_f = 2/(dmax tc) from the joint's
#     solreffriction/solimpfriction (MuJoCo's defaults (0.02, 1) and (0.9, 0.95, ...):
#     b_f = 105 /s) and the regulariser R = (1 - d)/d A (d = 0.9). Saturated, it is
#     f = -f_c sign(a + b_f theta_dot), a the hinge's acceleration without the row: Coulomb's
#     law for the rate about 1/b_f = 9.5 ms ahead rather than the present one; unsaturated,
#     near rest, it is a stiff damper (a soft stiction). So:
#   * torques: on the random states of (d), wherever every row follows Coulomb's law
#     (f = -f_c sign(theta_dot) to SATURATION_REL), MuJoCo's inverse dynamics with its own
#     friction-loss forces must agree with rrs3 at TORQUE_REL_TOL; every other row must lie in
#     the band |theta_dot| <= BAND_MARGIN |theta_ddot| / b_f, and they must be the minority
#     (3 of 180 rows seen);
#   * simulation: MuJoCo with friction loss, driven by rrs3's torques (f_c sign(theta_dot),
#     0 at rest) in WINDOW-second windows over the first DRIVE_DURATION seconds (two stops at
#     rest), departs from the trajectory around the stops by the friction's softness, not the
#     connect softness of (c): 3.6e-4 rad, the same at h and h/2 (3.62e-4, 3.63e-4). The
#     bound COULOMB_SIM_TOL = 1e-3 leaves a margin of about 3; the same run driven by the
#     torques without rrs3's Coulomb term (those of the f_c = 0 model) deviates by 8.6e-3 and
#     must exceed the bound, so the check sees the friction and its sign.

DRIVE = {"gear_ratio": 100.0, "rotor_inertia": 1.2e-4, "viscous": 2.0, "coulomb": 5.0}
DRIVE_STATES = 60  # random states of (d) and (e)
DRIVE_DURATION = 3.0  # s of the trajectory simulated in (d) and (e)
COULOMB_SIM_TOL = 1e-3  # m, rad: windowed deviation of (e) at step h (seen 3.6e-4)
SATURATION_REL = 1e-9  # a friction-loss row follows Coulomb's law when |f + f_c sign(qvel)| <= this f_c
BAND_MARGIN = 1.5  # rows off Coulomb's law must have |theta_dot| <= this |theta_ddot| / b_f


def drive_models(rrs3: Rrs3, workdir: Path) -> dict:
    """Model files of the checked model with drives: {"viscous": f_c = 0, "coulomb": f_c > 0},
    the drive the model's own [actuator] section (if it has one, with its f_c or DRIVE's if that
    is 0) or DRIVE, and the drive used."""
    text = rrs3.run("model")
    own = tomllib.loads(text).get("actuator")
    drive = dict(DRIVE)
    if own:
        drive.update({k: float(own[k]) for k in DRIVE if k in own})
        if drive["coulomb"] == 0.0:
            drive["coulomb"] = DRIVE["coulomb"]
    # The model without its [actuator] section (the section runs to the next one or the end).
    kept, inside = [], False
    for line in text.splitlines():
        if line.strip().startswith("["):
            inside = line.strip() == "[actuator]"
        if not inside:
            kept.append(line)
    base = "\n".join(kept) + "\n"
    files = {}
    for name, coulomb in (("viscous", 0.0), ("coulomb", drive["coulomb"])):
        section = "\n[actuator]\n" + "".join(
            f"{k} = {v!r}\n" for k, v in {**drive, "coulomb": coulomb}.items())
        path = workdir / f"drives_{name}.toml"
        path.write_text(base + section)
        files[name] = path
    return {"files": files, "drive": drive}


def check_drive_torques(mech_v: Mechanism, rrs3_v: Rrs3, mech_c: Mechanism, rrs3_c: Rrs3,
                        rng: np.random.Generator, n: int, f_c: float) -> dict:
    """Checks (d) and (e), torques: MuJoCo's inverse dynamics (armature, damping, and for the
    Coulomb model the friction-loss forces of its own solve at the state under rrs3's torques)
    against every method of rrs3 dynamics, on n random states in mode ooo."""
    mode = "ooo"
    rows = []
    while len(rows) < n:
        s = random_states(rng, 1)[0]
        try:
            rows.append((s, rrs3_v.ik(s[:3], mode)))
        except CheckFailed as e:
            if "unreachable" not in str(e):
                raise
    states = np.array([r[0] for r in rows])
    worst = {"viscous": {m: 0.0 for m in METHODS}, "coulomb": {m: 0.0 for m in METHODS}}
    # MuJoCo's friction-loss damping rate b_f = 2 / (dmax tc) of the actuated hinges.
    tc = float(mech_c.m.dof_solref[mech_c.theta_v[0], 0])
    dmax = float(mech_c.m.dof_solimp[mech_c.theta_v[0], 1])
    b_f = 2.0 / (dmax * tc)
    coulomb_rows, other_rows, outside_band, other_worst = 0, 0, 0, 0.0
    for name, mech, rrs3 in (("viscous", mech_v, rrs3_v), ("coulomb", mech_c, rrs3_c)):
        ours = {m: rrs3.dynamics(states, mode, m) for m in METHODS}
        for k, (s, ik) in enumerate(rows):
            qpos = mech.qpos_from_ik(ik)
            qvel, psi_z_dot = mech.solve_qvel(qpos, s[3:6])
            qacc = mech.solve_qacc(qpos, qvel, psi_z_dot, s[3:6], s[6:9])
            friction = None
            coulomb_law = True
            if name == "coulomb":
                friction, f_theta = mech.friction_loss(qpos, qvel, ours["lagrange"][k])
                theta_dot, theta_ddot = qvel[mech.theta_v], qacc[mech.theta_v]
                law = np.abs(f_theta + f_c * np.sign(theta_dot)) <= SATURATION_REL * f_c
                coulomb_rows += int(np.sum(law))
                other_rows += int(np.sum(~law))
                # Rows off Coulomb's law must be inside the band |theta_dot| < |theta_ddot|/b_f.
                outside_band += int(np.sum(~law & (np.abs(theta_dot) > BAND_MARGIN * np.abs(theta_ddot) / b_f)))
                coulomb_law = bool(np.all(law))
            tau_mj, _ = mech.inverse_dynamics(qpos, qvel, qacc, friction)
            for method, tau in ours.items():
                err = float(np.max(np.abs(tau_mj - tau[k])))
                if coulomb_law:
                    worst[name][method] = max(worst[name][method], err / np.max(np.abs(tau[k])))
                else:
                    other_worst = max(other_worst, err)
    return {"states": n, "mode": mode,
            "viscous_torque_rel_err_by_method": worst["viscous"],
            "coulomb_torque_rel_err_by_method": worst["coulomb"],
            "friction_damping_rate_per_s": b_f,
            "friction_rows_coulomb": coulomb_rows,
            "friction_rows_soft": other_rows,
            "friction_rows_soft_outside_band": outside_band,
            "soft_state_torque_diff_max_nm": other_worst,
            "passed": (max(worst["viscous"].values()) <= TORQUE_REL_TOL
                       and max(worst["coulomb"].values()) <= TORQUE_REL_TOL
                       and outside_band == 0 and other_worst <= 2 * f_c * (1 + SATURATION_REL)
                       and coulomb_rows >= other_rows)}


def head_of(traj: Trajectory, duration: float) -> Trajectory:
    """The first `duration` seconds of a trajectory (whole samples)."""
    k = int(np.searchsorted(traj.times, duration + 1e-9, side="right"))
    torques = None if traj.torques is None else traj.torques[:k]
    return Trajectory(f"{traj.name}, first {traj.times[k - 1]:.2f} s", traj.mode,
                      traj.times[:k], traj.samples[:k], torques)


def check_drive_simulation(mech: Mechanism, rrs3: Rrs3, workdir: Path) -> dict:
    """Check (d), simulation: the windowed runs of (c) over the first DRIVE_DURATION seconds of
    the trajectory, on the model with armature and damping."""
    traj = head_of(trajectory_from_rrs3(rrs3, workdir), DRIVE_DURATION)
    return check_simulation(mech, rrs3, traj, full_run=False)


def check_coulomb_simulation(mech: Mechanism, rrs3: Rrs3, rrs3_viscous: Rrs3, workdir: Path) -> dict:
    """Check (e), simulation: MuJoCo with friction loss, driven by rrs3's torques (f_c sign) in
    WINDOW-second windows over the first DRIVE_DURATION seconds at step h, must stay within
    COULOMB_SIM_TOL of the trajectory; driven by the torques without the Coulomb term (those of
    the f_c = 0 model) it must not (the check sees the friction)."""
    traj = head_of(trajectory_from_rrs3(rrs3, workdir), DRIVE_DURATION)
    h = traj.timestep()
    n = int(round(traj.duration / h))
    grid = traj.states(np.arange(2 * n + 1) * (0.5 * h))
    names = ["z_m", "psi_x_rad", "psi_y_rad"]
    out = {"trajectory": traj.name, "duration_s": traj.duration, "window_s": WINDOW,
           "timestep_s": h, "coulomb_tol": COULOMB_SIM_TOL,
           "friction_solref": [float(v) for v in mech.m.dof_solref[mech.theta_v[0]]],
           "friction_solimp": [float(v) for v in mech.m.dof_solimp[mech.theta_v[0]]]}
    for key, runner in (("deviation_max", rrs3), ("deviation_max_without_coulomb", rrs3_viscous)):
        run = simulate(mech, rrs3, traj, runner.dynamics(grid, traj.mode), h, WINDOW)
        out[key] = dict(zip(names, map(float, np.max(np.abs(run["deviation"]), axis=0))))
    mech.m.opt.timestep = h
    mech.m.eq_solref[:, 0] = 2 * h
    w, wo = max(out["deviation_max"].values()), max(out["deviation_max_without_coulomb"].values())
    out["passed"] = bool(w <= COULOMB_SIM_TOL < wo)
    return out


# --------------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rrs3", type=Path, default=REPO / "target" / "release" / "rrs3",
                    help="the rrs3 binary (default: target/release/rrs3)")
    ap.add_argument("--model", type=Path, default=None, help="TOML model file (default: embedded)")
    ap.add_argument("--json", type=Path, default=REPO / "out" / "mujoco_check.json",
                    help="JSON summary (default: out/mujoco_check.json)")
    ap.add_argument("--states", type=int, default=200, help="random states of check (b)")
    ap.add_argument("--seed", type=int, default=SEED)
    args = ap.parse_args(argv)
    start = time.monotonic()
    rrs3 = Rrs3(args.rrs3, args.model)
    summary = {"mujoco_version": mujoco.__version__, "seed": args.seed, "checks": {}}
    try:
        summary["rrs3_version"] = rrs3.run("--version").strip()
        # Which model is checked: the report shows this summary only for the same model.
        summary["model"] = {"file": args.model.name if args.model else "embedded default",
                            "fingerprint": model_fingerprint(rrs3.run("model"))}
    except (CheckFailed, OSError) as e:
        print(f"mujoco_check: {e}", file=sys.stderr)
        return 1
    ok = True
    try:
        with tempfile.TemporaryDirectory() as tmp:
            xml = Path(tmp, "rrs3.xml")
            rrs3.export_mjcf(xml)
            mech = Mechanism(xml)
            a = check_assembly(mech)
            summary["checks"]["a_assembly"] = a
            print(f"(a) assembly at the keyframe: max |efc_pos| = {a['keyframe_efc_pos_max_m']:.2e} m, "
                  f"site gap {a['keyframe_site_gap_max_m']:.2e} m (tol {ASSEMBLY_TOL:.0e}); "
                  f"total mass {a['total_mass_kg']:.4f} kg: {'ok' if a['passed'] else 'FAILED'}")
            rng = np.random.default_rng(args.seed)
            b = check_torques(mech, rrs3, rng, args.states)
            summary["checks"]["b_inverse_dynamics"] = b
            print(f"(b) torques, {b['states']} random states, modes {','.join(b['modes'])}: "
                  f"max rel. difference {b['torque_rel_err_max']:.2e} (Lagrange; virtual work "
                  f"{b['torque_rel_err_by_method']['virtual-work']:.2e}, multibody "
                  f"{b['torque_rel_err_by_method']['multibody']:.2e}; tol {TORQUE_REL_TOL:.0e}); "
                  f"IK assembly gap {b['ik_assembly_gap_max_m']:.1e} m; "
                  f"off-axis leg inertia effect {b['offaxis_inertia_effect_rel']:.1e}; "
                  f"Jdot qvel vs finite difference {b['jdot_qvel_vs_finite_difference_rel']:.1e}: "
                  f"{'ok' if b['passed'] else 'FAILED'}")
            traj = trajectory_from_rrs3(rrs3, Path(tmp))
            c = check_simulation(mech, rrs3, traj)
            summary["checks"]["c_simulation"] = c
            w, rl = c["windowed_deviation_max_h_half"], c["rigid_limit_deviation_max"]
            drift = c["open_loop_time_to_1e-6_s"], c["open_loop_time_to_1e-3_s"]
            drift_text = ", ".join(f"{lvl} after {t:.2f} s" if t is not None else f"never {lvl}"
                                   for lvl, t in zip((">1e-6", ">1e-3"), drift))
            print(f"(c) simulation, {c['trajectory']}, {c['duration_s']:.2f} s in {WINDOW} s windows: "
                  f"max deviation {max(w.values()):.1e} m|rad (tol {RAW_TOL:.0e}); "
                  f"h -> h/2 ratio {c['softness_ratio']:.2f} (expected 4); rigid-loop limit "
                  f"{max(rl.values()):.1e} (tol {RIGID_TOL:.0e}); loop gap {max(c['loop_gap_max_m']):.1e} m; "
                  f"open-loop growth rate up to {c['growth_rate_max_per_s']:.1f} /s, uninterrupted "
                  f"run drifts {drift_text}: {'ok' if c['passed'] else 'FAILED'}")
            ok = a["passed"] and b["passed"] and c["passed"]
            # (d), (e): the drives.
            dm = drive_models(rrs3, Path(tmp))
            summary["drive"] = dm["drive"]
            mechs, runners = {}, {}
            for name, path in dm["files"].items():
                runners[name] = Rrs3(args.rrs3, path)
                xml_d = Path(tmp, f"drives_{name}.xml")
                runners[name].export_mjcf(xml_d)
                mechs[name] = Mechanism(xml_d)
            f_c = dm["drive"]["coulomb"]
            dt = check_drive_torques(mechs["viscous"], runners["viscous"], mechs["coulomb"],
                                     runners["coulomb"], rng, DRIVE_STATES, f_c)
            dv = check_drive_simulation(mechs["viscous"], runners["viscous"], Path(tmp, "dv"))
            summary["checks"]["d_drive_torques"] = dt
            summary["checks"]["d_drive_simulation"] = dv
            vt, ct = dt["viscous_torque_rel_err_by_method"], dt["coulomb_torque_rel_err_by_method"]
            wv = dv["windowed_deviation_max_h_half"]
            drive = dm["drive"]
            print(f"(d) drives (armature {drive['gear_ratio']**2 * drive['rotor_inertia']:g} kg m^2, "
                  f"damping {drive['viscous']:g} N m s/rad): torques, {dt['states']} random states, max rel. "
                  f"difference {max(vt.values()):.2e} (Lagrange {vt['lagrange']:.2e}, virtual work "
                  f"{vt['virtual-work']:.2e}, multibody {vt['multibody']:.2e}; tol {TORQUE_REL_TOL:.0e}); "
                  f"simulation, {dv['duration_s']:.2f} s in {WINDOW} s windows: max deviation "
                  f"{max(wv.values()):.1e} m|rad (tol {RAW_TOL:.0e}), h -> h/2 ratio {dv['softness_ratio']:.2f}, "
                  f"rigid-loop limit {max(dv['rigid_limit_deviation_max'].values()):.1e} (tol {RIGID_TOL:.0e}): "
                  f"{'ok' if dt_ok(dt, 'viscous') and dv['passed'] else 'FAILED'}")
            de = check_coulomb_simulation(mechs["coulomb"], runners["coulomb"], runners["viscous"],
                                          Path(tmp, "dc"))
            summary["checks"]["e_coulomb_simulation"] = de
            we, wo = max(de["deviation_max"].values()), max(de["deviation_max_without_coulomb"].values())
            print(f"(e) Coulomb friction (frictionloss {f_c:g} N m, solreffriction {de['friction_solref']}, "
                  f"b_f {dt['friction_damping_rate_per_s']:.0f} /s): torques where MuJoCo's row follows "
                  f"Coulomb's law ({dt['friction_rows_coulomb']} of {dt['friction_rows_coulomb'] + dt['friction_rows_soft']} rows), "
                  f"max rel. difference {max(ct.values()):.2e} (tol {TORQUE_REL_TOL:.0e}); the other rows "
                  f"in the band |theta_dot| < {BAND_MARGIN} |theta_ddot|/b_f: {dt['friction_rows_soft'] - dt['friction_rows_soft_outside_band']} of {dt['friction_rows_soft']}; "
                  f"simulation, {de['duration_s']:.2f} s in {WINDOW} s windows at h: max deviation {we:.1e} m|rad "
                  f"(tol {COULOMB_SIM_TOL:.0e}; without rrs3's Coulomb term {wo:.1e}): "
                  f"{'ok' if dt_ok(dt, 'coulomb') and de['passed'] else 'FAILED'}")
            ok = ok and dt["passed"] and dv["passed"] and de["passed"]
    except (CheckFailed, OSError, ValueError) as e:
        print(f"mujoco_check: {e}", file=sys.stderr)
        summary["error"] = str(e)
        ok = False
    summary["passed"] = bool(ok)
    summary["table"] = summary_table(summary["checks"])
    summary["runtime_s"] = time.monotonic() - start
    args.json.parent.mkdir(parents=True, exist_ok=True)
    tmp_json = args.json.with_suffix(".json.tmp")
    tmp_json.write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    os.replace(tmp_json, args.json)
    print(f"mujoco_check: {'passed' if ok else 'FAILED'} in {summary['runtime_s']:.1f} s; summary in {args.json}")
    return 0 if ok else 1


def dt_ok(dt: dict, name: str) -> bool:
    """Whether the torques of drive variant `name` of check (d)/(e) passed."""
    worst = max(dt[f"{name}_torque_rel_err_by_method"].values())
    if name == "viscous":
        return worst <= TORQUE_REL_TOL
    return dt["passed"]


def model_fingerprint(toml_text: str) -> str:
    """FNV-1a 64 of the model's canonical TOML (what `rrs3 model` prints), as rrs3 computes
    it (rrs3::report::mujoco::model_fingerprint)."""
    h = 0xcbf29ce484222325
    for b in toml_text.encode():
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return "fnv1a64:%016x" % h


def summary_table(checks: dict) -> list:
    """The rows the report shows: check, quantity, value (SI), unit, limit, passed."""
    rows = []

    def row(check, quantity, value, unit, limit=None, passed=None):
        rows.append({"check": check, "quantity": quantity, "value": value, "unit": unit,
                     "limit": limit, "passed": passed})
    a = checks.get("a_assembly")
    if a:
        gap = max(a["keyframe_efc_pos_max_m"], a["keyframe_site_gap_max_m"])
        row("(a) assembly", "constraint gap at the keyframe", gap, "m",
            f"≤ {ASSEMBLY_TOL:.0e} m", gap <= ASSEMBLY_TOL)
        row("(a) assembly", "total mass", a["total_mass_kg"], "kg")
    b = checks.get("b_inverse_dynamics")
    if b:
        for method, name in (("lagrange", "Lagrange"), ("virtual-work", "virtual work"),
                             ("multibody", "multibody")):
            e = b["torque_rel_err_by_method"][method]
            row("(b) torques", f"MuJoCo vs {name}, worst relative difference "
                f"({b['states']} states)", e, "", f"≤ {TORQUE_REL_TOL:.0e}", e <= TORQUE_REL_TOL)
        g = b["ik_assembly_gap_max_m"]
        row("(b) torques", "constraint gap at the IK configurations", g, "m",
            f"≤ {ASSEMBLY_TOL:.0e} m", g <= ASSEMBLY_TOL)
        o = b["offaxis_inertia_effect_rel"]
        row("(b) torques", "effect of the off-axis leg inertia (relative)", o, "",
            f"≤ {OFFAXIS_REL_TOL:.0e}", o <= OFFAXIS_REL_TOL)
        j = b["jdot_qvel_vs_finite_difference_rel"]
        row("(b) torques", "J̇·q̇ against a finite difference (relative)", j, "",
            f"≤ {JDOT_FD_TOL:.0e}", j <= JDOT_FD_TOL)
    c = checks.get("c_simulation")
    if c:
        units = {"z_m": ("O7z", "m"), "psi_x_rad": ("ψx", "rad"), "psi_y_rad": ("ψy", "rad")}
        for key, (name, unit) in units.items():
            d = c["windowed_deviation_max_h_half"][key]
            row("(c) simulation", f"{name} deviation, step h/2, {c['window_s']} s windows", d,
                unit, f"≤ {c['raw_tol']:.0e} {unit}", d <= c["raw_tol"])
        for key, (name, unit) in units.items():
            d = c["rigid_limit_deviation_max"][key]
            row("(c) simulation", f"{name} deviation extrapolated to rigid constraints", d,
                unit, f"≤ {c['rigid_limit_tol']:.0e} {unit}", d <= c["rigid_limit_tol"])
        lo, hi = c["ratio_range"]
        r = c["softness_ratio"]
        row("(c) simulation", "deviation ratio step h to h/2 (4 expected)", r, "",
            f"{lo:g} to {hi:g}", lo <= r <= hi)
        row("(c) simulation", "open-loop growth rate (information)", c["growth_rate_max_per_s"],
            "1/s")
    d = checks.get("d_drive_torques")
    if d:
        for variant, label in (("viscous", "(d) drives"), ("coulomb", "(e) Coulomb friction")):
            e = max(d[f"{variant}_torque_rel_err_by_method"].values())
            row(label, f"torques, MuJoCo vs rrs3, worst relative difference ({d['states']} states)",
                e, "", f"≤ {TORQUE_REL_TOL:.0e}", e <= TORQUE_REL_TOL)
        u = d["friction_rows_soft_outside_band"]
        row("(e) Coulomb friction", "friction-loss rows off Coulomb's law outside the band "
            f"|θ̇| < {BAND_MARGIN}·|θ̈|/b_f (of {d['friction_rows_soft']})", u, "", "0", u == 0)
    dv = checks.get("d_drive_simulation")
    if dv:
        w = max(dv["windowed_deviation_max_h_half"].values())
        row("(d) drives", f"deviation, step h/2, {dv['window_s']} s windows, {dv['duration_s']:.1f} s",
            w, "m|rad", f"≤ {dv['raw_tol']:.0e}", w <= dv["raw_tol"])
        r = max(dv["rigid_limit_deviation_max"].values())
        row("(d) drives", "deviation extrapolated to rigid constraints", r, "m|rad",
            f"≤ {dv['rigid_limit_tol']:.0e}", r <= dv["rigid_limit_tol"])
        lo, hi = dv["ratio_range"]
        row("(d) drives", "deviation ratio step h to h/2 (4 expected)", dv["softness_ratio"], "",
            f"{lo:g} to {hi:g}", lo <= dv["softness_ratio"] <= hi)
    de = checks.get("e_coulomb_simulation")
    if de:
        w = max(de["deviation_max"].values())
        row("(e) Coulomb friction", f"deviation, step h, {de['window_s']} s windows, "
            f"{de['duration_s']:.1f} s", w, "m|rad", f"≤ {de['coulomb_tol']:.0e}",
            w <= de["coulomb_tol"])
        wo = max(de["deviation_max_without_coulomb"].values())
        row("(e) Coulomb friction", "the same without rrs3's Coulomb term", wo, "m|rad",
            f"> {de['coulomb_tol']:.0e}", wo > de["coulomb_tol"])
    return rows


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


if __name__ == "__main__":
    sys.exit(main())
