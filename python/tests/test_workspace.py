"""tilt_capacity against `rrs3 workspace --z Z --json`."""

import numpy as np
import pytest

import rrs3
from conftest import close, run_cli
import json


@pytest.mark.parametrize("z,mode", [(0.9, "ooo"), (1.1, "ooo"), (0.9, "oio")])
def test_tilt_capacity_matches_the_command_line(model, z, mode):
    out = json.loads(run_cli("workspace", "--z", z, "--mode", mode, "--resolution", 21,
                             "--json").stdout)
    cap, az, rays = rrs3.tilt_capacity(model, z, mode=mode)
    close(cap, out["tilt_capacity_rad"])
    close(az, out["tilt_capacity_azimuth_rad"], scale=np.pi)
    assert rays.shape == (720, 2) and rays.dtype == np.float64
    # The capacity bounds every ray (refined between rays, so at most the smallest sampled one).
    assert cap <= rays[:, 1].min() + 1e-12 and cap > 0


def test_tilt_capacity_errors(model):
    with pytest.raises(ValueError, match="azimuths"):
        rrs3.tilt_capacity(model, 0.9, n_azimuth=10)
    with pytest.raises(ValueError, match="min_serial"):
        rrs3.tilt_capacity(model, 0.9, min_serial=-1.0)
    cap, _, rays = rrs3.tilt_capacity(model, 3.0)  # the home of the tilt is out of reach
    assert cap == 0.0 and (rays[:, 1] == 0).all()
