"""rrs3: kinematic and dynamic analysis of 3-RRS parallel manipulators, NumPy in and out.

Units are SI everywhere (m, rad, s, kg, N, N·m); frames are those of the Rust library: base
frame O0-xyz with z up, legs at alpha = 0°, 120°, 240°, platform orientation
R = X(psi_x)·Y(psi_y)·Z(psi_z), task coordinates x = (O7z, psi_x, psi_y). theta (lower link)
and phi (upper link) are absolute angles from the horizontal radial direction, positive
pointing the link downwards; tau_i is the torque actuator i applies to its lower link.

Arrays are float64; C-contiguous float64 inputs are read in place, other real arrays and
sequences are converted once. A batch is an array of shape (N, 3); a single state of shape
(3,) gives results without the N axis. Batches run in parallel with the GIL released.

Errors are exceptions of typed classes, subclasses of ValueError, with the numbers as
attributes (``leg``, ``shortfall``, ``measure``, ``singularity``, ``index``, ``t``; None when
they do not apply): ModelError, UnreachableError, SingularityError. Bad shapes raise
ValueError, bad dtypes TypeError.

>>> import numpy as np, rrs3
>>> model = rrs3.Model.default()
>>> theta, phi, ok = rrs3.ik(model, [0.9, np.radians(-10), np.radians(15)], mode="ooo")
>>> np.degrees(theta).round(2).tolist()
[-27.83, -32.4, -44.0]
"""

from ._rrs3 import (
    MODES,
    Assembly,
    Model,
    ModelError,
    SimulationResult,
    SingularityError,
    TrajectoryResult,
    UnreachableError,
    Velocity,
    export_mjcf,
    fk,
    inverse_dynamics,
    simulate,
    tilt_capacity,
    trajectory,
    velocity,
)

from ._rrs3 import ik as _ik

__version__ = "0.1.0"


def ik(model, x, mode=None):
    """Inverse kinematics of task coordinates x = (O7z m, psi_x rad, psi_y rad), shape (3,) or
    (N, 3).

    Returns (theta, phi, mask): theta and phi (rad, in (-pi, pi]) of the eight working modes
    in the order of ``MODES``, shape (N, 8, 3), NaN where the pose is out of reach, and the
    boolean mask of the solutions that exist, shape (N, 8); with ``mode="ooo"`` (three
    letters, 'o' elbow-out, 'i' elbow-in per leg) shapes (N, 3), (N, 3) and (N,). A 1-D x
    drops the N axis. Raises ValueError for a bad mode or shape, TypeError for a bad dtype.
    """
    # Keyword arguments are matched here: the extension is called positionally (under the
    # stable ABI of Python 3.9 its keyword matching decodes every name, ~0.5 us per call).
    return _ik(model, x, mode)


# workspace_map, workspace and design.sweep join this list when the library's workspace maps
# and design analyses are wrapped: each is one function of the extension (python/src) and
# one entry of the stubs (_rrs3.pyi), with a pure-Python `design` submodule for the sweep's
# executor.
__all__ = [
    "MODES",
    "Assembly",
    "Model",
    "ModelError",
    "SimulationResult",
    "SingularityError",
    "TrajectoryResult",
    "UnreachableError",
    "Velocity",
    "export_mjcf",
    "fk",
    "ik",
    "inverse_dynamics",
    "simulate",
    "tilt_capacity",
    "trajectory",
    "velocity",
]
