"""Type stubs of the rrs3 extension (rrs3._rrs3), re-exported by the rrs3 package.

SI units everywhere: m, rad, s, kg, N, N·m. Base frame O0-xyz, z up; task coordinates
x = (O7z, psi_x, psi_y). A "batch" argument has shape (3,) or (N, 3); results keep the N axis
only when the input has it.
"""

from os import PathLike
from typing import List, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]
ArrayLike = npt.ArrayLike
Method = Literal["virtual-work", "lagrange", "multibody"]

MODES: Tuple[str, ...]
"""The eight working modes in the order of ik's mode axis: 'ooo', 'ooi', ... 'iii'
('o' elbow-out: sin(phi - theta) < 0; 'i' elbow-in), legs 1, 2, 3."""

class ModelError(ValueError):
    """A model that cannot be used (unreadable file, malformed TOML, value out of range,
    geometry that assembles nowhere)."""

    leg: Optional[int]
    shortfall: Optional[float]
    measure: Optional[float]
    singularity: Optional[str]
    index: Optional[int]
    t: Optional[float]

class UnreachableError(ValueError):
    """A pose out of reach. ``leg`` (1-based) and ``shortfall`` (m, how far the sphere centre
    lies outside the leg's reach |l1 - l2| .. l1 + l2) when a leg is the cause; ``index`` the
    failing row of a batch; ``t`` the time (s) of a failing trajectory sample."""

    leg: Optional[int]
    shortfall: Optional[float]
    measure: Optional[float]
    singularity: Optional[str]
    index: Optional[int]
    t: Optional[float]

class SingularityError(ValueError):
    """A singular velocity or force map. ``singularity`` is 'serial' (a leg stretched or
    folded; ``leg`` says which) or 'parallel' (the platform moves with the actuators locked);
    ``measure`` is the singularity measure there (serial: min |sin(phi - theta)|; parallel:
    inverse condition number of the scaled leg constraint Jacobian; 0 = singular)."""

    leg: Optional[int]
    shortfall: Optional[float]
    measure: Optional[float]
    singularity: Optional[str]
    index: Optional[int]
    t: Optional[float]

class Model:
    """A validated, immutable 3-RRS model. Attributes are read-only; ``with_`` makes variations.
    Picklable (as its TOML text); equal when every parameter is equal."""

    @staticmethod
    def default() -> Model:
        """The IZTECH manipulator with the paper's load case (50 kg payload, external force
        (100, 200, 150) N at O7)."""
    @staticmethod
    def from_toml(path_or_text: Union[str, PathLike]) -> Model:
        """A model from TOML text (a str containing a newline or '=') or from a file path.
        Raises ModelError with the file, key and reason."""
    def to_toml(self) -> str:
        """The model as TOML (the format of ``rrs3 model``); ``from_toml`` reads it back exactly."""
    def with_(
        self,
        *,
        gravity: float = ...,
        base_radius: float = ...,
        platform_radius: float = ...,
        lower_link_length: float = ...,
        upper_link_length: float = ...,
        lower_link_mass: float = ...,
        lower_link_com_distance: float = ...,
        lower_link_inertia: float = ...,
        upper_link_mass: float = ...,
        upper_link_com_distance: float = ...,
        upper_link_inertia: float = ...,
        platform_mass: float = ...,
        platform_com_offset: float = ...,
        platform_inertia: ArrayLike = ...,
        payload_mass: float = ...,
        payload_com_offset: float = ...,
        payload_inertia: ArrayLike = ...,
        payload: None = ...,
        external_force: Optional[ArrayLike] = ...,
    ) -> Model:
        """A copy with the given parameters changed, validated again (ModelError if invalid).
        ``payload=None`` removes the payload, ``external_force=None`` the external force; a
        model without payload gets one from payload_mass, payload_com_offset and
        payload_inertia given together. Unknown names raise TypeError."""
    @property
    def gravity(self) -> float:
        """g (m/s²), acting along -z of the base frame."""
    @property
    def base_radius(self) -> float:
        """b: circumradius of the base triangle of active joints B_i (m)."""
    @property
    def platform_radius(self) -> float:
        """p: circumradius of the platform triangle of sphere centres S_i (m)."""
    @property
    def lower_link_length(self) -> float:
        """l1: active axis to elbow axis (m)."""
    @property
    def upper_link_length(self) -> float:
        """l2: elbow axis to sphere centre (m)."""
    @property
    def lower_link_mass(self) -> float:
        """m1 (kg)."""
    @property
    def lower_link_com_distance(self) -> float:
        """d1: centre of mass from the active axis along the link (m)."""
    @property
    def lower_link_inertia(self) -> float:
        """I1: about the centre of mass, parallel to the joint axes (kg·m²)."""
    @property
    def upper_link_mass(self) -> float:
        """m2 (kg)."""
    @property
    def upper_link_com_distance(self) -> float:
        """d2: centre of mass from the elbow axis along the link (m)."""
    @property
    def upper_link_inertia(self) -> float:
        """I2: about the centre of mass, parallel to the joint axes (kg·m²)."""
    @property
    def platform_mass(self) -> float:
        """mp (kg)."""
    @property
    def platform_com_offset(self) -> float:
        """dp: centre of mass from O7 along w (m)."""
    @property
    def platform_inertia(self) -> Tuple[float, float, float]:
        """(Ipu, Ipv, Ipw): principal inertia about the centre of mass in uvw (kg·m²)."""
    @property
    def payload_mass(self) -> Optional[float]:
        """Payload mass (kg), None without payload."""
    @property
    def payload_com_offset(self) -> Optional[float]:
        """Payload centre of mass from O7 along w (m)."""
    @property
    def payload_inertia(self) -> Optional[Tuple[float, float, float]]:
        """Payload principal inertia about its centre of mass in uvw (kg·m²)."""
    @property
    def external_force(self) -> Optional[Tuple[float, float, float]]:
        """Constant force at O7 (N, base frame), None without one."""

@overload
def ik(model: Model, x: ArrayLike, mode: None = None) -> Tuple[F64, F64, Bool]: ...
@overload
def ik(model: Model, x: ArrayLike, mode: str) -> Tuple[F64, F64, Bool]: ...
def ik(model: Model, x: ArrayLike, mode: Optional[str] = None) -> Tuple[F64, F64, Bool]:
    """Inverse kinematics (SPEC §3.1).

    x: task coordinates (O7z m, psi_x rad, psi_y rad), shape (3,) or (N, 3).
    Without ``mode``: (theta, phi, mask), theta and phi (rad, wrapped to (-pi, pi]) of the
    eight working modes in the order of ``MODES``, shape (N, 8, 3); mask (N, 8) True where the
    solution exists; NaN where the pose is out of reach (all eight then, since a leg that
    cannot reach has no solution in any mode). With ``mode="ooo"``: shapes (N, 3), (N, 3),
    (N,). Never raises for unreachable poses (see the mask); raises ValueError for a bad mode
    or shape, TypeError for a bad dtype."""

class Assembly:
    """One real assembly mode of forward kinematics."""

    o7: F64
    """O7, the platform centre (m, base frame), shape (3,)."""
    psi: F64
    """(psi_x, psi_y, psi_z) (rad), shape (3,)."""
    x: F64
    """Task coordinates (O7z, psi_x, psi_y) (m, rad, rad), shape (3,)."""
    phi: F64
    """Upper link angles phi (rad), shape (3,)."""
    residual: float
    """max over the three sphere pairs of | |S_i - S_k|² - 3p² | (m²)."""
    mode: Optional[str]
    """Working mode ('ooo', ...), None when a leg is exactly stretched or folded."""

def fk(model: Model, theta: ArrayLike) -> List[Assembly]:
    """Forward kinematics (SPEC §3.2): every real assembly mode of the active joint angles
    theta (rad, shape (3,)), sorted as ``rrs3 fk`` prints them. Raises UnreachableError when
    no assembly mode exists."""

class Velocity:
    """Task → joint rates and accelerations; each array has shape (N, 3) (or (3,)); the
    measures (N,) (or scalars as 0-d arrays)."""

    theta_dot: F64
    """theta_dot (rad/s)."""
    theta_ddot: F64
    """theta_ddot (rad/s²)."""
    phi_dot: F64
    """phi_dot (rad/s)."""
    phi_ddot: F64
    """phi_ddot (rad/s²)."""
    dependent_dot: F64
    """(O7x_dot, O7y_dot, psi_z_dot) (m/s, m/s, rad/s)."""
    dependent_ddot: F64
    """(O7x_ddot, O7y_ddot, psi_z_ddot) (m/s², m/s², rad/s²)."""
    omega: F64
    """Platform angular velocity (rad/s, base frame)."""
    alpha: F64
    """Platform angular acceleration (rad/s², base frame)."""
    serial_measure: F64
    """min over legs of |sin(phi - theta)| (0 = serial singularity, 1 = best)."""
    parallel_measure: F64
    """Inverse condition number of the leg constraint Jacobian, rotations scaled by p."""

def velocity(
    model: Model,
    x: ArrayLike,
    x_dot: ArrayLike,
    x_ddot: Optional[ArrayLike] = None,
    mode: str = "ooo",
) -> Velocity:
    """Velocity and acceleration analysis (SPEC §3.3), task → joint, of states x (m, rad),
    x_dot (m/s, rad/s), x_ddot (m/s², rad/s²; default zero), each (3,) or (N, 3) of the same
    shape. Raises UnreachableError (leg, shortfall) or SingularityError (singularity, leg,
    measure), with ``index`` the failing row of a batch."""

@overload
def inverse_dynamics(
    model: Model,
    x: ArrayLike,
    x_dot: ArrayLike,
    x_ddot: ArrayLike,
    method: Method = "virtual-work",
    mode: str = "ooo",
    reactions: Literal[False] = False,
) -> F64: ...
@overload
def inverse_dynamics(
    model: Model,
    x: ArrayLike,
    x_dot: ArrayLike,
    x_ddot: ArrayLike,
    method: Method = "virtual-work",
    mode: str = "ooo",
    reactions: Literal[True] = ...,
) -> Tuple[F64, F64]: ...
def inverse_dynamics(
    model: Model,
    x: ArrayLike,
    x_dot: ArrayLike,
    x_ddot: ArrayLike,
    method: Method = "virtual-work",
    mode: str = "ooo",
    reactions: bool = False,
) -> Union[F64, Tuple[F64, F64]]:
    """Inverse dynamics (SPEC §4): actuator torques tau (N·m), shape (N, 3) (or (3,)), of
    states x, x_dot, x_ddot (SI) under gravity, payload and external force. tau_i is the
    torque actuator i applies to its lower link about its joint axis Z(alpha_i)·(0, 1, 0).
    ``method``: "virtual-work" (SPEC §4.1), "lagrange" (§4.2) or "multibody" (§5). With
    ``reactions=True`` returns (tau, forces): forces[..., i, :] is the force of upper link i
    on the platform at S_i (N, base frame), from the Lagrange multipliers. Batches run on the
    library's parallel batch with the GIL released. Raises UnreachableError or
    SingularityError with ``index`` the failing row."""

class TrajectoryResult:
    """An analysed trajectory, the columns of ``rrs3 trajectory``'s trajectory.csv; N samples."""

    t: F64
    """Time (s), (N,)."""
    x: F64
    """(O7z, psi_x, psi_y) (m, rad), (N, 3); x_dot, x_ddot their rates and accelerations."""
    x_dot: F64
    x_ddot: F64
    dependent: F64
    """(O7x, O7y, psi_z) (m, m, rad), (N, 3), and their derivatives below."""
    dependent_dot: F64
    dependent_ddot: F64
    theta: F64
    """theta (rad), (N, 3), and its derivatives below."""
    theta_dot: F64
    theta_ddot: F64
    phi: F64
    """phi (rad), (N, 3), and its derivatives below."""
    phi_dot: F64
    phi_ddot: F64
    tau_virtual_work: F64
    """Actuator torques by virtual work (N·m), (N, 3)."""
    tau_lagrange: F64
    """Actuator torques by Lagrange's equations (N·m), (N, 3)."""
    sphere_forces: F64
    """Force of upper link i on the platform at S_i (N, base frame), (N, 3, 3)."""
    actuator_power: F64
    """sum tau_i theta_dot_i (W), (N,)."""
    power_residual: F64
    """sum tau_i theta_dot_i + F·O7_dot - d/dt(T + V) (W), (N,): zero up to round-off."""
    serial_measure: F64
    parallel_measure: F64
    mode: str
    def __len__(self) -> int: ...

TrajectorySource = Union[None, str, PathLike, ArrayLike]

def trajectory(
    model: Model,
    trajectory: TrajectorySource = None,
    rate: float = 1000.0,
    mode: Optional[str] = None,
) -> TrajectoryResult:
    """Samples and analyses a trajectory at ``rate`` Hz (first and last instants included):
    None for the embedded default (9 s, 8 waypoints), TOML text or a file path (the format of
    the README), or waypoint rows (t s, z m, psi_x rad, psi_y rad) of shape (K, 4). ``mode``
    overrides the file's (default "ooo"). The trajectory is checked against the workspace
    first: UnreachableError / SingularityError carry ``t`` (s) and ``leg``."""

class SimulationResult:
    """A simulated run, the columns of ``rrs3 simulate``'s simulation.csv; N samples."""

    t: F64
    """Time (s), (N,)."""
    x_ref: F64
    """Reference (O7z, psi_x, psi_y) (m, rad), (N, 3)."""
    x: F64
    """Simulated (O7z, psi_x, psi_y) (m, rad), (N, 3)."""
    error: F64
    """x - x_ref (m, rad), (N, 3)."""
    x_dot: F64
    """Simulated rates (m/s, rad/s), (N, 3)."""
    tau: F64
    """Applied torques after the limit (N·m), (N, 3)."""
    saturated: Bool
    """True where the torque limit clipped, (N,)."""
    completed: bool
    """Whether the run reached the trajectory's end."""
    stopped: Optional[str]
    """Why it stopped early, or None."""
    plant: str
    """'reduced' or 'multibody'."""
    def __len__(self) -> int: ...

def simulate(
    model: Model,
    trajectory: TrajectorySource = None,
    *,
    controller: Literal["computed-torque", "pd"] = "computed-torque",
    engine: Literal["reduced", "multibody"] = "reduced",
    torques: Optional[ArrayLike] = None,
    rate: float = 1000.0,
    substeps: int = 1,
    payload_error: float = 0.0,
    torque_limit: Optional[float] = None,
    noise_z: float = 0.0,
    noise_psi: float = 0.0,
    noise_z_dot: float = 0.0,
    noise_psi_dot: float = 0.0,
    seed: int = 1,
    bandwidth: Optional[float] = None,
    stop_error: float = 0.05,
    stop_error_psi: Optional[float] = None,
    mode: Optional[str] = None,
) -> SimulationResult:
    """Forward dynamics of a trajectory, as ``rrs3 simulate``: from rest at the first
    waypoint over the trajectory's duration. Closed loop at ``rate`` Hz with ``controller``
    (its model's payload ``payload_error`` off, torques clipped at ``torque_limit`` N·m,
    seeded sensor noise: noise_z m, noise_psi rad, noise_z_dot m/s, noise_psi_dot rad/s,
    ``bandwidth`` rad/s replacing the default gains), or open loop from ``torques`` rows
    (t s, tau1, tau2, tau3 N·m), interpolated linearly, stopping once the z error passes
    ``stop_error`` (m) or a tilt error ``stop_error_psi`` (rad, default 2.86°). ``engine``: the reduced model or the multibody module."""

def export_mjcf(
    model: Model,
    x: Optional[ArrayLike] = None,
    mode: str = "ooo",
    timestep: Optional[float] = None,
) -> str:
    """The mechanism as MuJoCo MJCF (SPEC §5; as ``rrs3 export-mjcf``): hinge chains, the
    platform a free body, <connect> loop closures, motors on the active hinges, and the
    keyframe 'ik_pose' assembled at x = (O7z m, psi_x rad, psi_y rad) (default
    (0.9, -10°, 15°)) in ``mode``. ``mujoco.MjModel.from_xml_string`` loads it."""

def tilt_capacity(
    model: Model,
    z: float,
    mode: str = "ooo",
    min_serial: float = 0.2,
    min_parallel: float = 0.05,
    n_azimuth: int = 720,
) -> Tuple[float, float, F64]:
    """Tilt capacity at height z (m), as ``rrs3 workspace --z``: (capacity, azimuth, rays).
    capacity is the largest tilt (rad) usable in every azimuth (serial measure >= min_serial,
    parallel >= min_parallel, and the model's joint limits), azimuth (rad) the direction that
    bounds it, rays the (azimuth rad, capacity rad) of each of n_azimuth (>= 720) rays, shape
    (n_azimuth, 2). Raises ValueError for bad thresholds or too few azimuths."""
