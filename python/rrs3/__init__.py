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
    Loci,
    TiltCapacity,
    TrajectoryResult,
    UnreachableError,
    Velocity,
    WorkspaceMap,
    WorkspaceStudy,
    export_mjcf,
    fk,
    inverse_dynamics,
    simulate,
    task_velocity,
    tilt_capacity,
    trajectory,
    velocity,
    workspace,
    workspace_map,
)

# ik is the extension's function itself (its arguments matched there: no Python frame).
from ._rrs3 import ik
from . import design

__version__ = "0.1.0"

# The design sweeps are the submodule `rrs3.design` (its chunks in the extension, the
# executor and result classes in python/rrs3/design.py, typed there).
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
    "WorkspaceMap",
    "WorkspaceStudy",
    "Loci",
    "TiltCapacity",
    "export_mjcf",
    "fk",
    "ik",
    "inverse_dynamics",
    "simulate",
    "task_velocity",
    "tilt_capacity",
    "trajectory",
    "velocity",
    "workspace",
    "workspace_map",
]
