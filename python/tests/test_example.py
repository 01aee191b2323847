"""The example of python/examples runs headless and draws the report's torque figure."""

import os
import pathlib
import subprocess
import sys

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "torque_figure.py"


def test_torque_figure_example_runs_headless(tmp_path):
    out = tmp_path / "torques.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(EXAMPLE), str(out)], env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    import matplotlib.image

    img = matplotlib.image.imread(out)
    assert img.shape[0] == 720 and img.shape[1] == 960  # 8 x 6 in at 120 dpi
    # Not a blank sheet: the curves put colour on it.
    assert np.unique(img.reshape(-1, img.shape[-1]), axis=0).shape[0] > 50
