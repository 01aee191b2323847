"""Type stubs of the rrs3 extension (rrs3._rrs3), re-exported by the rrs3 package.

SI units everywhere: m, rad, s, kg, N, N·m. Base frame O0-xyz, z up; task coordinates
x = (O7z, psi_x, psi_y). A "batch" argument has shape (3,) or (N, 3); results keep the N axis
only when the input has it.
"""

from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, overload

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
    @property
    def limits(self) -> Dict[str, Any]:
        """The joint limits of the ``[limits]`` section: ``theta`` and ``elbow`` (lo, hi) (rad),
        ``sphere_cone`` the cone half-angle (rad), ``sphere_axis`` None for the home direction
        or a unit vector (radial, tangential, normal) of the corner frame; None where absent.
        A fresh dict: changing it does not change the model."""
    @property
    def home(self) -> Optional[Tuple[float, float, float]]:
        """The home pose (O7z m, psi_x rad, psi_y rad) of the model file, None if not given."""

@overload
def ik(model: Model, x: ArrayLike, mode: None = None) -> Tuple[F64, F64, Bool]: ...
@overload
def ik(model: Model, x: ArrayLike, mode: str) -> Tuple[F64, F64, Union[Bool, np.bool_]]: ...
def ik(
    model: Model, x: ArrayLike, mode: Optional[str] = None
) -> Tuple[F64, F64, Union[Bool, np.bool_]]:
    """Inverse kinematics (SPEC §3.1).

    x: task coordinates (O7z m, psi_x rad, psi_y rad), shape (3,) or (N, 3).
    Without ``mode``: (theta, phi, mask), theta and phi (rad, wrapped to (-pi, pi]) of the
    eight working modes in the order of ``MODES``, shape (N, 8, 3); mask (N, 8) True where the
    solution exists; NaN where the pose is out of reach (all eight then, since a leg that
    cannot reach has no solution in any mode). With ``mode="ooo"``: shapes (N, 3), (N, 3),
    (N,); for a 1-D x the mask is then a NumPy bool scalar. Never raises for unreachable poses (see the mask); raises ValueError for a bad mode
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
    multiplicity: int
    """How many assembly modes coincide in this pose: 1 for a simple root, k >= 2 at a
    multiple root (or an unproven near-fold double root)."""
    singular: bool
    """Whether the closure Jacobian d(E12, E23, E31)/d(phi) is ill-conditioned here: a fold of
    the assembly (parallel singularity) at or near this pose; True when multiplicity > 1."""

def fk(model: Model, theta: ArrayLike) -> List[Assembly]:
    """Forward kinematics (SPEC §3.2): every real assembly mode of the active joint angles
    theta (rad, shape (3,)), sorted as ``rrs3 fk`` prints them. Raises UnreachableError when
    no assembly mode exists."""

def task_velocity(
    model: Model,
    x: ArrayLike,
    theta_dot: ArrayLike,
    theta_ddot: Optional[ArrayLike] = None,
    mode: str = "ooo",
) -> Tuple[F64, F64]:
    """Joint -> task, as ``rrs3 velocity --theta-rates``: (x_dot, x_ddot), the task rates
    (m/s, rad/s, rad/s) and accelerations (m/s^2, rad/s^2, rad/s^2) of the actuator rates
    theta_dot (rad/s) and accelerations theta_ddot (rad/s^2, default 0) at task coordinates x
    (shape (3,) or (N, 3), the same for every argument) in ``mode``. Valid at serial
    singularities; raises SingularityError at a parallel one, UnreachableError off reach."""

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

class TiltCapacity:
    """The tilt capacity at one height, as ``rrs3 workspace --z``."""

    z: float
    """Height O7z (m)."""
    capacity: float
    """The largest tilt (rad) usable in every azimuth: serial measure >= min_serial,
    parallel >= min_parallel, and the model's joint limits."""
    azimuth: float
    """The azimuth (rad, from the base x axis) of the tilt direction that bounds it."""
    rays: F64
    """(azimuth rad, capacity rad) of each ray, shape (n_azimuth, 2)."""

def tilt_capacity(
    model: Model,
    z: float,
    mode: str = "ooo",
    min_serial: float = 0.2,
    min_parallel: float = 0.05,
    n_azimuth: int = 720,
) -> TiltCapacity:
    """Tilt capacity at height z (m), as ``rrs3 workspace --z``, over n_azimuth (>= 720) rays.
    Raises ValueError for bad thresholds or too few azimuths."""

class Loci:
    """The singularity loci of a map, curves of (psi_x, psi_y) (rad)."""

    parallel: List[F64]
    """Curves of the parallel singularity (det A = 0), each of shape (M, 2) (rad)."""
    serial: List[F64]
    """Curves of the serial singularity (a leg stretched or folded), each (M, 2) (rad)."""

class WorkspaceMap:
    """Every measure of the N x N map over (psi_x, psi_y) in [-tilt_max, tilt_max]^2 at one
    height, as ``rrs3 workspace --z`` (its map.csv and summary.json). Arrays of shape (N, N)
    have rows psi_x and columns psi_y; measures are NaN at unreachable nodes."""

    z: float
    """Height O7z (m)."""
    mode: str
    """Working mode, e.g. 'ooo'."""
    tilt_max: float
    """Half-width of the grid (rad)."""
    resolution: int
    """N, nodes per side."""
    psi: F64
    """The grid values of psi_x and of psi_y (rad), shape (N,)."""
    psi_x: F64
    """psi_x at each node (rad), (N, N)."""
    psi_y: F64
    """psi_y at each node (rad), (N, N)."""
    tilt: F64
    """Tilt of the platform normal from the base z axis (rad), (N, N)."""
    azimuth: F64
    """Azimuth of the tilt direction (rad), (N, N)."""
    reachable: Bool
    """Inverse kinematics has a solution in the mode, (N, N)."""
    unreachable_leg: npt.NDArray[np.int64]
    """The first leg (1-based) out of reach, 0 where reachable, (N, N)."""
    usable: Bool
    """Measures above the thresholds and joint limits kept, (N, N)."""
    serial: F64
    """Serial measure min |sin(phi - theta)| (0 = singular, 1 = best), (N, N)."""
    parallel: F64
    """Parallel measure, the inverse condition number (0 = singular), (N, N)."""
    conditioning: F64
    """Inverse condition number of the task-to-joint velocity map, (N, N)."""
    speed_ratio_max: F64
    """Largest joint-rate to task-rate ratio (rad/m), (N, N)."""
    speed_ratio_min: F64
    """Smallest joint-rate to task-rate ratio (rad/m), (N, N)."""
    margins: F64
    """Joint-limit margins of the worst leg: theta, elbow, sphere cone (rad), (N, N, 3); NaN
    without that limit."""
    margin_legs: npt.NDArray[np.int64]
    """The leg (1-based) of each margin, (N, N, 3)."""
    tau_static: F64
    """Static actuator torques (gravity, payload, external load) (N m), (N, N, 3)."""
    det_a: F64
    """Normalised determinant of the constraint matrix A, (N, N)."""
    leg_reach: F64
    """Normalised inverse-kinematics discriminant per leg (< 0: out of reach), (N, N, 3)."""
    area: float
    """The usable area connected to (0, 0) (rad^2)."""
    loci: Loci
    """The singularity loci."""

def workspace_map(
    model: Model,
    z: float,
    mode: str = "ooo",
    tilt_max: float = ...,
    resolution: int = 201,
    min_serial: float = 0.2,
    min_parallel: float = 0.05,
) -> WorkspaceMap:
    """The resolution x resolution map over (psi_x, psi_y) in [-tilt_max, tilt_max]^2 (rad,
    default 40 deg) at height z (m), as ``rrs3 workspace --z``. Runs in parallel with the GIL
    released. Raises ValueError for a bad grid (tilt_max outside (0, pi/2), resolution
    outside 3..=4001), thresholds or z."""

class WorkspaceStudy:
    """The whole 3-D workspace of one mode, as ``rrs3 workspace --json`` (without ``--z``)."""

    mode: str
    """Working mode, e.g. 'ooo'."""
    heave_range: F64
    """The zero-tilt heave range [lo, hi] of O7z (m), shape (2,)."""
    heights: F64
    """The heights of the study, equally spaced over the heave range (m), (n_heights,)."""
    areas: F64
    """The usable area connected to (0, 0) at each height, from an n_map x n_map map over
    [-tilt_max, tilt_max]^2 (rad^2), (n_heights,)."""
    tilt_capacity: F64
    """The tilt capacity at each height (rad), (n_heights,)."""
    tilt_capacity_azimuth: F64
    """The azimuth bounding it at each height (rad), (n_heights,)."""
    volume: float
    """Integral of the area over the heave range (m rad^2)."""
    best_z: float
    """The height of the largest tilt capacity (m)."""
    best_tilt_capacity: float
    """The largest tilt capacity (rad)."""
    home: F64
    """The home pose x = (O7z, psi_x, psi_y) (m, rad, rad), shape (3,)."""
    tilt_max: float
    """Half-width of the maps' grid (rad)."""

def workspace(
    model: Model,
    mode: str = "ooo",
    tilt_max: float = ...,
    min_serial: float = 0.2,
    min_parallel: float = 0.05,
    n_heights: int = 41,
    n_map: int = 101,
    n_azimuth: int = 720,
) -> WorkspaceStudy:
    """The whole 3-D workspace of one mode, as ``rrs3 workspace --json``. GIL released.
    Raises ValueError for bad thresholds or grids."""

class Design:
    """A validated design problem: the design file of ``rrs3 design`` (TOML, SI). Pickled as
    its TOML text with the absolute directory its relative ``base`` and ``trajectory`` paths
    are read from. Re-exported as ``rrs3.design.Design``."""

    @staticmethod
    def from_toml(path_or_text: Union[str, "PathLike[str]"]) -> "Design":
        """A design from TOML text (a str with a newline or '=') or a file path. Raises
        ValueError naming the file, line and key of a bad entry."""
    toml: str
    """The TOML text of the design file."""
    source: str
    """The file it came from ('<design text>' for text)."""
    parameters: Tuple[str, ...]
    """Names of the free parameters (lengths, m), the columns of ``params``."""
    bounds: F64
    """Ranges [lo, hi] of the free parameters (m), shape (P, 2)."""
    metrics: Tuple[str, ...]
    """Names of the measured metrics, the columns of ``metrics``."""
    units: Dict[str, str]
    """SI unit of each measured metric: moving_mass kg, tilt_capacity rad, peak_torque and
    rms_torque N m, peak_speed rad/s, peak_power W."""
    objectives: Dict[str, str]
    """{metric: 'minimise' | 'maximise'}."""
    best_by: str
    """The objective that picks the best design."""
    samples: int
    """Number of sweep samples."""
    seed: int
    """Seed of the scrambled Sobol sequence."""
    def model(self, params: Sequence[float]) -> Model:
        """The complete model of free-parameter values (m, in ``parameters`` order), masses
        scaled by the design's rules (what ``best.toml`` holds). Raises ModelError."""

def _sweep_chunk(design: Design, start: int, stop: int) -> Tuple[F64, F64, Bool, List[str]]: ...
def _sweep_summary(
    design: Design,
    index: npt.NDArray[np.int64],
    params: F64,
    metrics: F64,
    feasible: Bool,
    reasons: List[str],
) -> Tuple[List[int], Optional[int], str]: ...
