"""export_mjcf: the command line's file, and a MuJoCo round trip (load, keyframe, mass)."""

import os

import numpy as np
import pytest

import rrs3
from conftest import run_cli

# scripts/python_test.sh installs mujoco and requires it; elsewhere the round trip is skipped.
if os.environ.get("RRS3_REQUIRE_ALL"):
    import mujoco
else:
    mujoco = pytest.importorskip("mujoco")


def test_export_equals_the_command_line(model, tmp_path):
    run_cli("export-mjcf", "--out", tmp_path / "m.xml")
    assert rrs3.export_mjcf(model) == (tmp_path / "m.xml").read_text()
    run_cli("export-mjcf", "--out", tmp_path / "n.xml", "--z", 0.85, "--psi-x", 5,
            "--psi-y", -8, "--mode", "ioi", "--timestep", 0.0005)
    xml = rrs3.export_mjcf(model, [0.85, np.radians(5), np.radians(-8)], mode="ioi",
                           timestep=0.0005)
    assert xml == (tmp_path / "n.xml").read_text()


@pytest.mark.parametrize("mode", ["ooo", "oio", "iii"])
def test_mujoco_loads_the_assembled_keyframe_with_the_models_mass(model, mode):
    x = np.array([0.9, np.radians(-10), np.radians(15)])
    m = mujoco.MjModel.from_xml_string(rrs3.export_mjcf(model, x, mode=mode))
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "ik_pose")
    assert key >= 0
    mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    rows = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert rows.sum() == 9  # three connect constraints, three rows each
    assert np.abs(d.efc_pos[: d.nefc][rows]).max() <= 1e-9
    # The keyframe's hinge angles are rrs3's theta and phi - theta of this mode.
    theta, phi, _ = rrs3.ik(model, x, mode=mode)
    def qpos(name):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert j >= 0, name
        return d.qpos[m.jnt_qposadr[j]]

    for i in range(3):
        q_theta, q_elbow = qpos(f"theta_{i + 1}"), qpos(f"elbow_{i + 1}")
        assert abs(q_theta - theta[i]) < 1e-12
        assert abs(np.angle(np.exp(1j * (q_elbow - (phi[i] - theta[i]))))) < 1e-12
    total = (3 * (model.lower_link_mass + model.upper_link_mass) + model.platform_mass
             + model.payload_mass)
    assert abs(m.body_mass.sum() - total) <= 1e-12 * total
