"""Speed of the Python package (not a test): run `python python/benchmarks/bench.py [--json]`.

- a batch of 10^6 virtual-work inverse-dynamics states from Python (array in, array out,
  GIL released, the library's parallel batch) against the same batch timed inside Rust
  (rrs3._rrs3._torques_batch_seconds: the library's batch alone, states built beforehand);
- one single-pose `ik` call from Python (one mode, and all eight);
- Pinocchio's Python `rnea` on this mechanism (its MJCF export as a kinematic tree: three leg
  chains and the free platform, nv = 12), when the `pin` package is installed.

Each figure is the median of several repetitions, after a warm-up.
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


def median_seconds(f, repeat):
    f()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def per_call_us(stmt, number, repeat=7):
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number * 1e6


def pinocchio_rnea_us(model):
    try:
        import pinocchio as pin
    except ImportError:
        return None, "pin not installed"
    import tempfile

    import re

    # Pinocchio's MJCF reader rejects the keyframe (its size differs from its own nq); the
    # tree does not need it.
    xml = re.sub(r"<keyframe>.*?</keyframe>", "", rrs3.export_mjcf(model), flags=re.S)
    with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as f:
        f.write(xml)
        path = f.name
    try:
        pm = pin.buildModelFromMJCF(path)
    finally:
        os.unlink(path)
    data = pm.createData()
    q = pin.neutral(pm)
    rng = np.random.default_rng(3)
    v, a = rng.standard_normal(pm.nv), rng.standard_normal(pm.nv)
    globals().update(pin=pin, pm=pm, data=data, q=q, v=v, a=a)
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
    py_s = median_seconds(lambda: rrs3.inverse_dynamics(model, x, xd, xdd), 5)
    rust_runs = [_rrs3._torques_batch_seconds(model, x, xd, xdd) for _ in range(6)][1:]
    rust_s = statistics.median(rust_runs)

    xi = np.array([0.9, np.radians(-10), np.radians(15)])
    ik_one = per_call_us(lambda: rrs3.ik(model, xi, mode="ooo"), 100000)
    ik_all = per_call_us(lambda: rrs3.ik(model, xi), 100000)
    id_one = per_call_us(lambda: rrs3.inverse_dynamics(model, xi, xd[0], xdd[0]), 50000)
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
