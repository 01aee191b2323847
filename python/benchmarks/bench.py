"""Speed of the Python package (not a test): run `python python/benchmarks/bench.py [--json]`.

- a batch of 10^6 virtual-work inverse-dynamics states from Python (array in, array out,
  GIL released, the library's parallel batch) against the same batch timed inside Rust
  (rrs3._rrs3._torques_batch_seconds: the library's batch alone, states built beforehand);
- one single-pose `ik` call from Python (one mode, and all eight);
- Pinocchio's Python `rnea` on this mechanism as a kinematic tree (three leg chains and the
  free platform, nv = 12), when the `pin` package is installed.

Each batch figure is the median of 7 interleaved repetitions after a warm-up; each per-call
figure the best of 25 repetitions of 20 000 calls (the least disturbed by other load).
"""

import json
import os
import platform
import statistics
import sys
import time
import timeit

import numpy as np

import rrs3
from rrs3 import _rrs3


def states(n, seed=1):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(0.8, 1.0, n), rng.uniform(-0.25, 0.25, (n, 2))])
    xd = rng.uniform(-1, 1, (n, 3)) * [0.2, 0.5, 0.5]
    xdd = rng.uniform(-1, 1, (n, 3)) * [1.0, 2.0, 2.0]
    return x, xd, xdd


def per_call_us(stmt, number, repeat=25):
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number * 1e6


def pinocchio_tree(pin, model):
    """This mechanism as a Pinocchio kinematic tree: per leg a revolute joint about the leg's
    y axis at B_i and the elbow at l1 along the link, and the platform (with the payload) on
    a free-flyer joint; masses, centres of mass and inertias of the model. (Pinocchio's MJCF
    reader keeps only the first body of the exported file, so the tree is built here.)"""
    pm = pin.Model()
    b, l1 = model.base_radius, model.lower_link_length

    def link(mass, com, inertia):
        return pin.Inertia(mass, np.array([com, 0.0, 0.0]), np.diag([0.1 * inertia, inertia, inertia]))

    for i in range(3):
        a = 2 * np.pi / 3 * i
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        j1 = pm.addJoint(0, pin.JointModelRY(), pin.SE3(rz, rz @ [b, 0.0, 0.0]), f"theta_{i + 1}")
        pm.appendBodyToJoint(j1, link(model.lower_link_mass, model.lower_link_com_distance,
                                      model.lower_link_inertia), pin.SE3.Identity())
        j2 = pm.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([l1, 0.0, 0.0])),
                         f"elbow_{i + 1}")
        pm.appendBodyToJoint(j2, link(model.upper_link_mass, model.upper_link_com_distance,
                                      model.upper_link_inertia), pin.SE3.Identity())
    jf = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "platform")
    for mass, offset, inertia in ((model.platform_mass, model.platform_com_offset, model.platform_inertia),
                                  (model.payload_mass, model.payload_com_offset, model.payload_inertia)):
        pm.appendBodyToJoint(jf, pin.Inertia(mass, np.array([0.0, 0.0, offset]), np.diag(inertia)),
                             pin.SE3.Identity())
    return pm


def pinocchio_rnea_us(model):
    try:
        import pinocchio as pin
    except ImportError:
        return None, "pin not installed"
    pm = pinocchio_tree(pin, model)
    data = pm.createData()
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
    v, a = rng.standard_normal(pm.nv), rng.standard_normal(pm.nv)
    us = per_call_us(lambda: pin.rnea(pm, data, q, v, a), 20000)
    return us, f"pin {pin.__version__}, nq = {pm.nq}, nv = {pm.nv}"


def rust_bench():
    """`rrs3 bench --json` of the same run (the library's own single-call figures), if the
    binary is there (RRS3_BIN or target/release/rrs3)."""
    import pathlib
    import subprocess

    root = pathlib.Path(__file__).resolve().parents[2]
    exe = os.environ.get("RRS3_BIN", str(root / "target" / "release" / "rrs3"))
    if not os.path.exists(exe):
        return {}
    return json.loads(subprocess.run([exe, "bench", "--json"], capture_output=True,
                                     text=True, check=True).stdout)


def main():
    model = rrs3.Model.default()
    n = 1_000_000
    x, xd, xdd = states(n)
    # Interleaved, so that both see the same load of the machine.
    rrs3.inverse_dynamics(model, x, xd, xdd)
    py_runs, rust_runs = [], []
    for _ in range(7):
        t0 = time.perf_counter()
        rrs3.inverse_dynamics(model, x, xd, xdd)
        py_runs.append(time.perf_counter() - t0)
        rust_runs.append(_rrs3._torques_batch_seconds(model, x, xd, xdd))
    py_s, rust_s = statistics.median(py_runs), statistics.median(rust_runs)

    xi = np.array([0.9, np.radians(-10), np.radians(15)])
    ik_one = per_call_us(lambda: rrs3.ik(model, xi, mode="ooo"), 20000)
    ik_all = per_call_us(lambda: rrs3.ik(model, xi), 20000)
    id_one = per_call_us(lambda: rrs3.inverse_dynamics(model, xi, xd[0], xdd[0]), 20000)
    pin_us, pin_note = pinocchio_rnea_us(model)
    rust = rust_bench()

    result = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}",
        "id_batch_1e6_python_s": py_s,
        "id_batch_1e6_rust_s": rust_s,
        "id_batch_ratio": py_s / rust_s,
        "ik_one_mode_us": ik_one,
        "ik_all_modes_us": ik_all,
        "id_one_state_us": id_one,
        "pinocchio_rnea_us": pin_us,
        "pinocchio": pin_note,
        "rust_ik_ns": rust.get("ik_ns"),
        "rust_id_virtual_work_ns": rust.get("id_virtual_work_ns"),
    }
    if "--json" in sys.argv:
        print(json.dumps(result, indent=2))
        return
    print(f"machine: {result['machine']}")
    print(f"inverse dynamics, 10^6 states, virtual work: Python {py_s * 1e3:.0f} ms, "
          f"Rust batch {rust_s * 1e3:.0f} ms, ratio {py_s / rust_s:.2f} (target <= 1.3)")
    print(f"ik, one pose, one mode: {ik_one:.2f} us per call (target <= 2 us); all 8 modes: {ik_all:.2f} us")
    print(f"inverse_dynamics, one state: {id_one:.2f} us per call")
    if rust:
        print(f"rrs3 bench in the same run (Rust, no Python): ik {rust['ik_ns']:.0f} ns, "
              f"virtual-work inverse dynamics {rust['id_virtual_work_ns']:.0f} ns")
    if pin_us is None:
        print(f"Pinocchio rnea: not measured ({pin_note})")
    else:
        print(f"Pinocchio rnea on this mechanism ({pin_note}): {pin_us:.2f} us per call")


if __name__ == "__main__":
    main()
