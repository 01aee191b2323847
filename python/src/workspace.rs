//! Workspace studies (`rrs3.tilt_capacity`, `rrs3.workspace_map`, `rrs3.workspace`) and their
//! typed results: `TiltCapacity`, `WorkspaceMap` (with its `Loci`) and `WorkspaceStudy`.
//! Angles in rad, heights in m, areas in rad², volumes in m·rad²; frames those of the model.

use pyo3::prelude::*;
use pyo3::types::PyList;

use super::{array_out, glue, small_array, OrRaise, PyModel};

/// The tilt capacity at one height (as `rrs3 workspace --z`).
#[pyclass(name = "TiltCapacity", module = "rrs3", frozen)]
pub(crate) struct PyTiltCapacity {
    /// Height O7z (m).
    #[pyo3(get)]
    z: f64,
    /// The largest tilt (rad) usable in every azimuth: serial and parallel measures above
    /// their thresholds and the model's joint limits kept.
    #[pyo3(get)]
    capacity: f64,
    /// The azimuth (rad, from the base x axis) of the tilt direction that bounds it.
    #[pyo3(get)]
    azimuth: f64,
    /// (azimuth rad, capacity rad) of every ray, shape (n_azimuth, 2).
    #[pyo3(get)]
    rays: Py<PyAny>,
}

#[pymethods]
impl PyTiltCapacity {
    fn __repr__(&self) -> String {
        format!(
            "TiltCapacity(z={}, capacity={}, azimuth={})",
            self.z, self.capacity, self.azimuth
        )
    }
}

/// Tilt capacity at height z (m): a `TiltCapacity` with the largest tilt (rad) usable in every
/// azimuth, the azimuth (rad) that bounds it, and (azimuth, capacity) of every ray.
#[pyfunction]
#[pyo3(signature = (model, z, mode="ooo", min_serial=0.2, min_parallel=0.05, n_azimuth=720))]
pub(crate) fn tilt_capacity(
    py: Python<'_>,
    model: &PyModel,
    z: f64,
    mode: &str,
    min_serial: f64,
    min_parallel: f64,
    n_azimuth: usize,
) -> PyResult<PyTiltCapacity> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let m = &model.inner;
    let (capacity, azimuth, rays) = py
        .detach(|| glue::tilt_capacity(m, z, mode, min_serial, min_parallel, n_azimuth))
        .or_raise(py)?;
    let n = rays.len();
    let flat: Vec<f64> = rays.iter().flat_map(|&(a, c)| [a, c]).collect();
    Ok(PyTiltCapacity {
        z,
        capacity,
        azimuth,
        rays: array_out(py, flat, &[n, 2]).unbind(),
    })
}

/// The singularity loci of a map: curves of (ψx, ψy) (rad).
#[pyclass(name = "Loci", module = "rrs3", frozen)]
pub(crate) struct PyLoci {
    /// Curves of the parallel singularity (det A = 0): a list of (M, 2) arrays (rad).
    #[pyo3(get)]
    parallel: Py<PyList>,
    /// Curves of the serial singularity (a leg stretched or folded): a list of (M, 2)
    /// arrays (rad).
    #[pyo3(get)]
    serial: Py<PyList>,
}

#[pymethods]
impl PyLoci {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Loci(parallel={} curves, serial={} curves)",
            self.parallel.bind(py).len(),
            self.serial.bind(py).len()
        )
    }
}

/// The curves of a locus as a list of (M, 2) arrays of (ψx, ψy) (rad).
fn curves_out(py: Python<'_>, curves: &[Vec<[f64; 2]>]) -> PyResult<Py<PyList>> {
    let items: Vec<Bound<'_, PyAny>> = curves
        .iter()
        .map(|c| array_out(py, c.iter().flatten().copied().collect(), &[c.len(), 2]))
        .collect();
    Ok(PyList::new(py, items)?.unbind())
}

/// Every measure of an N×N map over (ψx, ψy) ∈ [−T, T]² at one height (as
/// `rrs3 workspace --z Z`: its map.csv and summary). Arrays of shape (N, N) have rows ψx and
/// columns ψy; measures are NaN where the pose is unreachable.
#[pyclass(name = "WorkspaceMap", module = "rrs3", frozen)]
pub(crate) struct PyWorkspaceMap {
    /// Height O7z (m).
    #[pyo3(get)]
    z: f64,
    /// Working mode, e.g. "ooo".
    #[pyo3(get)]
    mode: String,
    /// Half-width T of the grid (rad).
    #[pyo3(get)]
    tilt_max: f64,
    /// The grid values of ψx and of ψy (rad), shape (N,).
    #[pyo3(get)]
    psi: Py<PyAny>,
    /// ψx at each node (rad), (N, N).
    #[pyo3(get)]
    psi_x: Py<PyAny>,
    /// ψy at each node (rad), (N, N).
    #[pyo3(get)]
    psi_y: Py<PyAny>,
    /// Tilt of the platform normal from the base z axis (rad), (N, N).
    #[pyo3(get)]
    tilt: Py<PyAny>,
    /// Azimuth of the tilt direction (rad), (N, N).
    #[pyo3(get)]
    azimuth: Py<PyAny>,
    /// Whether inverse kinematics has a solution in the mode, bool (N, N).
    #[pyo3(get)]
    reachable: Py<PyAny>,
    /// The first leg (1-based) out of reach, 0 where reachable, int64 (N, N).
    #[pyo3(get)]
    unreachable_leg: Py<PyAny>,
    /// Whether the pose is usable (measures above the thresholds, limits kept), bool (N, N).
    #[pyo3(get)]
    usable: Py<PyAny>,
    /// Serial measure min |sin(φ − θ)| (0 = singular, 1 = best), (N, N).
    #[pyo3(get)]
    serial: Py<PyAny>,
    /// Parallel measure (inverse condition number; 0 = singular), (N, N).
    #[pyo3(get)]
    parallel: Py<PyAny>,
    /// Inverse condition number of the task-to-joint velocity map, (N, N).
    #[pyo3(get)]
    conditioning: Py<PyAny>,
    /// Largest joint-rate to task-rate ratio (rad/m), (N, N).
    #[pyo3(get)]
    speed_ratio_max: Py<PyAny>,
    /// Smallest joint-rate to task-rate ratio (rad/m), (N, N).
    #[pyo3(get)]
    speed_ratio_min: Py<PyAny>,
    /// Joint-limit margins of the worst leg: θ, elbow and sphere cone (rad), (N, N, 3); NaN
    /// without that limit.
    #[pyo3(get)]
    margins: Py<PyAny>,
    /// The leg (1-based) of each margin, int64 (N, N, 3).
    #[pyo3(get)]
    margin_legs: Py<PyAny>,
    /// Static actuator torques (gravity, payload, external load) (N·m), (N, N, 3).
    #[pyo3(get)]
    tau_static: Py<PyAny>,
    /// Normalised determinant of the constraint matrix A, (N, N).
    #[pyo3(get)]
    det_a: Py<PyAny>,
    /// Normalised inverse-kinematics discriminant per leg (< 0: out of reach), (N, N, 3).
    #[pyo3(get)]
    leg_reach: Py<PyAny>,
    /// The usable area connected to (0, 0) (rad²).
    #[pyo3(get)]
    area: f64,
    /// The singularity loci of the map.
    #[pyo3(get)]
    loci: Py<PyLoci>,
}

#[pymethods]
impl PyWorkspaceMap {
    /// N, the nodes per side.
    #[getter]
    fn resolution(&self, py: Python<'_>) -> PyResult<usize> {
        self.psi.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "WorkspaceMap(z={}, mode={:?}, tilt_max={}, resolution={}, area={})",
            self.z,
            self.mode,
            self.tilt_max,
            self.resolution(py)?,
            self.area
        ))
    }
}

/// Every measure of an N×N map over (ψx, ψy) ∈ [−T, T]² at height z (m), as
/// `rrs3 workspace --z Z`: a `WorkspaceMap`.
#[pyfunction]
#[pyo3(signature = (model, z, mode="ooo", tilt_max=40f64.to_radians(), resolution=201, min_serial=0.2, min_parallel=0.05))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn workspace_map(
    py: Python<'_>,
    model: &PyModel,
    z: f64,
    mode: &str,
    tilt_max: f64,
    resolution: usize,
    min_serial: f64,
    min_parallel: f64,
) -> PyResult<PyWorkspaceMap> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let m = &model.inner;
    let (map, loci, area) = py
        .detach(|| glue::workspace_map(m, z, mode, tilt_max, resolution, min_serial, min_parallel))
        .or_raise(py)?;
    let n = map.n;
    let cells = &map.cells;
    // One helper per kind of column: a number per node, a number where reachable (else
    // NaN), three numbers where reachable, a flag, and integers.
    let grid = |shape: &[usize], data: Vec<f64>| array_out(py, data, shape).unbind();
    let each = |f: fn(&glue::PoseMeasures) -> f64| grid(&[n, n], cells.iter().map(f).collect());
    let measure = |f: fn(&glue::PoseMeasures) -> f64| {
        grid(
            &[n, n],
            cells
                .iter()
                .map(|c| if c.reachable { f(c) } else { f64::NAN })
                .collect(),
        )
    };
    let per_leg = |f: fn(&glue::PoseMeasures) -> [f64; 3]| {
        grid(
            &[n, n, 3],
            cells
                .iter()
                .flat_map(|c| if c.reachable { f(c) } else { [f64::NAN; 3] })
                .collect(),
        )
    };
    let flag = |f: fn(&glue::PoseMeasures) -> bool| {
        array_out(py, cells.iter().map(f).collect(), &[n, n]).unbind()
    };
    let loci = Py::new(
        py,
        PyLoci {
            parallel: curves_out(py, &loci.parallel)?,
            serial: curves_out(py, &loci.serial)?,
        },
    )?;
    Ok(PyWorkspaceMap {
        z: map.z,
        mode: mode.to_string(),
        tilt_max: map.tilt_max,
        psi: small_array(py, &map.psi).unbind(),
        psi_x: each(|c| c.psi_x),
        psi_y: each(|c| c.psi_y),
        tilt: each(|c| c.tilt),
        azimuth: each(|c| c.azimuth),
        reachable: flag(|c| c.reachable),
        unreachable_leg: array_out(
            py,
            cells.iter().map(|c| c.unreachable_leg as i64).collect(),
            &[n, n],
        )
        .unbind(),
        usable: flag(|c| c.usable),
        serial: measure(|c| c.serial),
        parallel: measure(|c| c.parallel),
        conditioning: measure(|c| c.conditioning),
        speed_ratio_max: measure(|c| c.speed_ratio_max),
        speed_ratio_min: measure(|c| c.speed_ratio_min),
        margins: per_leg(|c| c.margins),
        margin_legs: array_out(
            py,
            cells
                .iter()
                .flat_map(|c| c.margin_legs.map(|l| l as i64))
                .collect(),
            &[n, n, 3],
        )
        .unbind(),
        tau_static: per_leg(|c| c.tau_static),
        det_a: measure(|c| c.det_a),
        leg_reach: grid(&[n, n, 3], cells.iter().flat_map(|c| c.leg_reach).collect()),
        area,
        loci,
    })
}

/// The whole 3-D workspace of one mode (as `rrs3 workspace --json` without `--z`).
#[pyclass(name = "WorkspaceStudy", module = "rrs3", frozen)]
pub(crate) struct PyWorkspaceStudy {
    /// Working mode, e.g. "ooo".
    #[pyo3(get)]
    mode: String,
    /// The zero-tilt heave range [lo, hi] of O7z (m), shape (2,).
    #[pyo3(get)]
    heave_range: Py<PyAny>,
    /// The heights of the study, equally spaced over the heave range (m), shape (H,).
    #[pyo3(get)]
    heights: Py<PyAny>,
    /// The usable area connected to (0, 0) at each height (rad²), shape (H,).
    #[pyo3(get)]
    areas: Py<PyAny>,
    /// The tilt capacity at each height (rad), shape (H,).
    #[pyo3(get)]
    tilt_capacity: Py<PyAny>,
    /// The azimuth bounding it at each height (rad), shape (H,).
    #[pyo3(get)]
    tilt_capacity_azimuth: Py<PyAny>,
    /// ∫ area dz over the heave range (m·rad²).
    #[pyo3(get)]
    volume: f64,
    /// The height of the largest tilt capacity (m).
    #[pyo3(get)]
    best_z: f64,
    /// The largest tilt capacity (rad).
    #[pyo3(get)]
    best_tilt_capacity: f64,
    /// The home pose x = (O7z, ψx, ψy) (m, rad, rad), shape (3,).
    #[pyo3(get)]
    home: Py<PyAny>,
    /// Half-width of the maps' grid (rad).
    #[pyo3(get)]
    tilt_max: f64,
}

#[pymethods]
impl PyWorkspaceStudy {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "WorkspaceStudy(mode={:?}, heave_range={}, volume={}, best_z={}, best_tilt_capacity={})",
            self.mode,
            self.heave_range.bind(py),
            self.volume,
            self.best_z,
            self.best_tilt_capacity
        )
    }
}

/// The whole 3-D workspace of one mode, as `rrs3 workspace --json` without `--z`: a
/// `WorkspaceStudy`.
#[pyfunction]
#[pyo3(signature = (model, mode="ooo", tilt_max=40f64.to_radians(), min_serial=0.2, min_parallel=0.05, n_heights=41, n_map=101, n_azimuth=720))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn workspace(
    py: Python<'_>,
    model: &PyModel,
    mode: &str,
    tilt_max: f64,
    min_serial: f64,
    min_parallel: f64,
    n_heights: usize,
    n_map: usize,
    n_azimuth: usize,
) -> PyResult<PyWorkspaceStudy> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let m = &model.inner;
    let (study, home) = py
        .detach(|| {
            glue::workspace(
                m,
                mode,
                tilt_max,
                min_serial,
                min_parallel,
                n_heights,
                n_map,
                n_azimuth,
            )
        })
        .or_raise(py)?;
    let caps = &study.capacities;
    let vector = |v: &[f64]| small_array(py, v).unbind();
    Ok(PyWorkspaceStudy {
        mode: mode.to_string(),
        heave_range: vector(&study.heave_range),
        heights: vector(&study.heights),
        areas: vector(&study.areas),
        tilt_capacity: vector(&caps.iter().map(|c| c.capacity).collect::<Vec<_>>()),
        tilt_capacity_azimuth: vector(&caps.iter().map(|c| c.azimuth).collect::<Vec<_>>()),
        volume: study.volume,
        best_z: study.best_z,
        best_tilt_capacity: study.best_capacity,
        home: vector(&home),
        tilt_max,
    })
}
