//! `rrs3._rrs3`: the Python extension of rrs3. This file turns NumPy arrays and Python values
//! into calls of [`glue`] (the only file that uses the library) and the results back into
//! arrays; it checks shapes and dtypes, releases the GIL around batches and raises the typed
//! exceptions. The public API, its documentation and type stubs live in the `rrs3` package
//! (`python/rrs3/`).
//!
//! Arrays are float64 and C-contiguous on the way in (others are converted once, with a clear
//! error for shapes and dtypes that cannot be used) and freshly allocated on the way out. A
//! leading batch dimension is kept: x of shape (3,) gives results without it, (N, 3) with it.

// A `glue::Failure` is ~130 bytes: it travels only to become a Python exception, on cold paths,
// so it is not boxed.
#![allow(clippy::result_large_err)]

mod glue;

use numpy::ndarray::{Array, IxDyn};
use numpy::{
    Element, IntoPyArray, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use rayon::prelude::*;

use glue::{Failure, Kind};

pyo3::create_exception!(
    rrs3,
    ModelError,
    PyValueError,
    "A model that cannot be used: unreadable file, malformed TOML, a value out of range, or a geometry that assembles nowhere."
);
pyo3::create_exception!(
    rrs3,
    UnreachableError,
    PyValueError,
    "A pose (or joint state) out of reach: `leg` (1-based) and `shortfall` (m) say which leg and by how far, when a leg is the cause."
);
pyo3::create_exception!(
    rrs3,
    SingularityError,
    PyValueError,
    "A singular velocity or force map: `singularity` is 'serial' or 'parallel', `measure` the singularity measure there (0 = singular), `leg` the leg of a serial one."
);

/// Batches at least this long run in parallel with the GIL released.
const PARALLEL_MIN_ROWS: usize = 512;

fn raise(py: Python<'_>, f: Failure) -> PyErr {
    let err = match f.kind {
        Kind::Model => ModelError::new_err(f.message),
        Kind::Unreachable => UnreachableError::new_err(f.message),
        Kind::Singularity => SingularityError::new_err(f.message),
        Kind::Value => PyValueError::new_err(f.message),
    };
    if f.kind != Kind::Value {
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail.
        let _ = v.setattr("leg", f.leg);
        let _ = v.setattr("shortfall", f.shortfall);
        let _ = v.setattr("measure", f.measure);
        let _ = v.setattr("singularity", f.singularity);
        let _ = v.setattr("index", f.index);
        let _ = v.setattr("t", f.t);
    }
    err
}

trait OrRaise<T> {
    fn or_raise(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> OrRaise<T> for Result<T, Failure> {
    fn or_raise(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|f| raise(py, f))
    }
}

// ---------------------------------------------------------------------------------------------
// Arrays in

/// A float64, C-contiguous array of rows of `width` numbers: shape (width,) or (N, width).
/// A batch is borrowed read-only (no copy) for as long as the call runs, also while the GIL
/// is released; a single row is copied out at once.
struct Rows<'py> {
    array: Option<PyReadonlyArrayDyn<'py, f64>>,
    /// The numbers of a single row (first `width` used).
    single: [f64; 4],
    /// N for a 2-D input, `None` for a single row.
    batch: Option<usize>,
    /// The input's shape, for messages.
    shape: Vec<usize>,
}

impl Rows<'_> {
    fn n(&self) -> usize {
        self.batch.unwrap_or(1)
    }
    fn slice(&self) -> &[f64] {
        match &self.array {
            Some(a) => a.as_slice().expect("converted to a C-contiguous array"),
            None => &self.single,
        }
    }
    fn row<const W: usize>(&self, k: usize) -> [f64; W] {
        let s = self.slice();
        std::array::from_fn(|j| s[W * k + j])
    }
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `obj` as a float64 C-contiguous array of rows of `width` (no copy when it already is one).
fn rows<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    width: usize,
    batch: bool,
) -> PyResult<Rows<'py>> {
    let py = obj.py();
    let array: Bound<'py, PyArrayDyn<f64>> = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) if a.is_c_contiguous() => a.clone(),
        _ => {
            if let Ok(u) = obj.cast::<PyUntypedArray>() {
                let kind = u.dtype().kind();
                if !matches!(kind, b'f' | b'i' | b'u') {
                    return Err(PyTypeError::new_err(format!(
                        "{name}: dtype {} is not a real number type (expected float64)",
                        u.dtype()
                    )));
                }
            }
            let np = py.import("numpy")?;
            let kwargs = PyDict::new(py);
            kwargs.set_item("dtype", np.getattr("float64")?)?;
            let converted = np
                .call_method("ascontiguousarray", (obj,), Some(&kwargs))
                .map_err(|e| {
                    PyTypeError::new_err(format!(
                        "{name}: cannot be read as an array of float64 numbers ({e})"
                    ))
                })?;
            converted.cast_into::<PyArrayDyn<f64>>().map_err(|_| {
                PyTypeError::new_err(format!("{name}: cannot be read as a float64 array"))
            })?
        }
    };
    let shape = array.shape().to_vec();
    let ok_batch = match shape.as_slice() {
        [w] if *w == width => Some(None),
        [n, w] if *w == width && batch => Some(Some(*n)),
        _ => None,
    };
    let Some(b) = ok_batch else {
        let expected = if batch {
            format!("({width},) or (N, {width})")
        } else {
            format!("({width},)")
        };
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape {expected}, got {}",
            shape_text(&shape)
        )));
    };
    if b.is_none() {
        let mut single = [0.0; 4];
        // SAFETY: the array is C-contiguous float64 and only read here, with the GIL held,
        // before any other Python code runs; no Rust reference to it outlives this copy.
        single[..width].copy_from_slice(unsafe { array.as_slice() }.expect("contiguous"));
        return Ok(Rows {
            array: None,
            single,
            batch: None,
            shape,
        });
    }
    Ok(Rows {
        array: Some(array.readonly()),
        single: [0.0; 4],
        batch: b,
        shape,
    })
}

/// Checks that `other` has the same batch as `x`.
fn same_batch(x: &Rows<'_>, other: &Rows<'_>, name: &str) -> PyResult<()> {
    if x.batch != other.batch {
        return Err(PyValueError::new_err(format!(
            "{name}: shape {} does not match x's shape {}",
            shape_text(&other.shape),
            shape_text(&x.shape)
        )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Arrays out

/// Results of fewer elements are copied into an array NumPy allocates (cheaper than handing
/// over a small `Vec`); larger ones hand their `Vec` over without a copy.
const COPY_MAX_ELEMENTS: usize = 4096;

fn array_out<'py, T: Element + Copy>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> Bound<'py, PyAny> {
    debug_assert_eq!(data.len(), shape.iter().product::<usize>());
    if data.len() <= COPY_MAX_ELEMENTS {
        // SAFETY: a new, C-ordered array of exactly data.len() elements, filled before it is
        // handed to Python.
        unsafe {
            let a = PyArrayDyn::<T>::new(py, shape, false);
            a.as_slice_mut()
                .expect("a new array is contiguous")
                .copy_from_slice(&data);
            return a.into_any();
        }
    }
    Array::from_shape_vec(IxDyn(shape), data)
        .expect("the data fill the shape")
        .into_pyarray(py)
        .into_any()
}

/// A 1-D float64 array with a copy of `data`.
fn small_array<'py>(py: Python<'py>, data: &[f64]) -> Bound<'py, PyAny> {
    // SAFETY: a new contiguous array of data.len() elements, filled before Python sees it.
    unsafe {
        let a = numpy::PyArray1::<f64>::new(py, [data.len()], false);
        a.as_slice_mut()
            .expect("a new array is contiguous")
            .copy_from_slice(data);
        a.into_any()
    }
}

/// The shape of a result with `tail` per row: the batch dimension kept if x had one.
fn out_shape(batch: Option<usize>, tail: &[usize]) -> Vec<usize> {
    batch.into_iter().chain(tail.iter().copied()).collect()
}

/// Runs `f(k, out_row)` for every row k < n, writing `width` numbers per row, in parallel with
/// the GIL released for long batches. The first failing row (lowest k) is reported.
fn for_rows<F>(py: Python<'_>, n: usize, width: usize, f: F) -> Result<Vec<f64>, Failure>
where
    F: Fn(usize, &mut [f64]) -> Result<(), Failure> + Sync + Send,
{
    let mut out = vec![0.0; n * width];
    if n < PARALLEL_MIN_ROWS {
        for (k, row) in out.chunks_exact_mut(width).enumerate() {
            f(k, row).map_err(|e| e.at_index(k))?;
        }
        return Ok(out);
    }
    py.detach(|| {
        let filled = out
            .par_chunks_exact_mut(width)
            .enumerate()
            .with_min_len(64)
            .try_for_each(|(k, row)| f(k, row));
        if filled.is_err() {
            // Threads stop at whichever failure they meet first: report the lowest row.
            let mut scratch = vec![0.0; width];
            for k in 0..n {
                f(k, &mut scratch).map_err(|e| e.at_index(k))?;
            }
        }
        Ok(out)
    })
}

/// Drops the "row k: " prefix and index of a failure in a single (unbatched) call.
fn unbatched(r: Result<Vec<f64>, Failure>, batch: Option<usize>) -> Result<Vec<f64>, Failure> {
    r.map_err(|mut f| {
        if batch.is_none() {
            if let Some(k) = f.index.take() {
                let prefix = format!("row {k}: ");
                if let Some(rest) = f.message.strip_prefix(&prefix) {
                    f.message = rest.to_string();
                }
            }
        }
        f
    })
}

// ---------------------------------------------------------------------------------------------
// Model

/// A validated, immutable 3-RRS model (SI units). See `rrs3.Model` in the stubs.
#[pyclass(name = "Model", module = "rrs3", frozen, eq)]
#[derive(PartialEq)]
struct PyModel {
    inner: glue::LibModel,
}

fn text_or_path(obj: &Bound<'_, PyAny>) -> PyResult<(Option<String>, Option<std::path::PathBuf>)> {
    if let Ok(s) = obj.cast::<PyString>() {
        let s: String = s.extract()?;
        if s.contains('\n') || s.contains('=') {
            return Ok((Some(s), None));
        }
        return Ok((None, Some(std::path::PathBuf::from(s))));
    }
    let os = obj.py().import("os")?;
    let path = os.call_method1("fspath", (obj,)).map_err(|_| {
        PyTypeError::new_err("expected TOML text (str) or a path (str or os.PathLike)")
    })?;
    Ok((
        None,
        Some(std::path::PathBuf::from(path.extract::<String>()?)),
    ))
}

macro_rules! getters {
    ($($name:ident: $doc:literal),* $(,)?) => {
        #[pymethods]
        impl PyModel {
            $(
                #[doc = $doc]
                #[getter]
                fn $name(&self) -> f64 {
                    glue::params(&self.inner).$name
                }
            )*
        }
    };
}

getters! {
    gravity: "Gravitational acceleration g (m/s²), acting along −z of the base frame.",
    base_radius: "b: circumradius of the base triangle of active joints B_i (m).",
    platform_radius: "p: circumradius of the platform triangle of sphere centres S_i (m).",
    lower_link_length: "l1: lower link length, active axis to elbow axis (m).",
    upper_link_length: "l2: upper link length, elbow axis to sphere centre (m).",
    lower_link_mass: "m1: lower link mass (kg).",
    lower_link_com_distance: "d1: lower link centre of mass from the active axis along the link (m).",
    lower_link_inertia: "I1: lower link moment of inertia about its centre of mass, parallel to the joint axes (kg·m²).",
    upper_link_mass: "m2: upper link mass (kg).",
    upper_link_com_distance: "d2: upper link centre of mass from the elbow axis along the link (m).",
    upper_link_inertia: "I2: upper link moment of inertia about its centre of mass, parallel to the joint axes (kg·m²).",
    platform_mass: "mp: platform mass (kg).",
    platform_com_offset: "dp: platform centre of mass from O7 along w (m).",
}

/// The keyword names accepted by `Model.with_`.
const WITH_KEYS: [&str; 19] = [
    "gravity",
    "base_radius",
    "platform_radius",
    "lower_link_length",
    "upper_link_length",
    "lower_link_mass",
    "lower_link_com_distance",
    "lower_link_inertia",
    "upper_link_mass",
    "upper_link_com_distance",
    "upper_link_inertia",
    "platform_mass",
    "platform_com_offset",
    "platform_inertia",
    "payload_mass",
    "payload_com_offset",
    "payload_inertia",
    "payload",
    "external_force",
];

fn triple(v: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let r = rows(v, name, 3, false)?;
    Ok(r.row::<3>(0))
}

#[pymethods]
impl PyModel {
    /// The IZTECH manipulator with the paper's load case (50 kg payload, force (100, 200, 150) N).
    #[staticmethod]
    fn default() -> Self {
        PyModel {
            inner: glue::model_default(),
        }
    }

    /// A model from TOML text (a str with a newline or '=') or a file path (str or PathLike).
    #[staticmethod]
    fn from_toml(py: Python<'_>, path_or_text: &Bound<'_, PyAny>) -> PyResult<Self> {
        let inner = match text_or_path(path_or_text)? {
            (Some(text), _) => glue::model_from_toml(&text, "<toml>"),
            (_, Some(path)) => glue::model_from_file(&path),
            _ => unreachable!(),
        }
        .or_raise(py)?;
        Ok(PyModel { inner })
    }

    /// The model as TOML text (the file format of `rrs3 model`).
    fn to_toml(&self) -> String {
        glue::model_to_toml(&self.inner)
    }

    /// Ip: platform principal inertia (Ipu, Ipv, Ipw) about its centre of mass in uvw (kg·m²).
    #[getter]
    fn platform_inertia(&self) -> (f64, f64, f64) {
        let i = glue::params(&self.inner).platform_inertia;
        (i[0], i[1], i[2])
    }

    /// Payload mass (kg), or None without a payload.
    #[getter]
    fn payload_mass(&self) -> Option<f64> {
        glue::params(&self.inner).payload.map(|p| p.0)
    }

    /// Payload centre of mass from O7 along w (m), or None.
    #[getter]
    fn payload_com_offset(&self) -> Option<f64> {
        glue::params(&self.inner).payload.map(|p| p.1)
    }

    /// Payload principal inertia about its centre of mass in uvw (kg·m²), or None.
    #[getter]
    fn payload_inertia(&self) -> Option<(f64, f64, f64)> {
        glue::params(&self.inner)
            .payload
            .map(|p| (p.2[0], p.2[1], p.2[2]))
    }

    /// Constant external force at O7 (N, base frame), or None.
    #[getter]
    fn external_force(&self) -> Option<(f64, f64, f64)> {
        glue::params(&self.inner)
            .external_force
            .map(|f| (f[0], f[1], f[2]))
    }

    /// A copy with some parameters changed (validated again); see the stubs for the keys.
    #[pyo3(signature = (**changes))]
    fn with_(&self, py: Python<'_>, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = glue::params(&self.inner);
        let Some(changes) = changes else {
            return Ok(PyModel {
                inner: self.inner.clone(),
            });
        };
        let mut payload = p.payload;
        let mut payload_parts: (Option<f64>, Option<f64>, Option<[f64; 3]>) = (None, None, None);
        for (k, v) in changes.iter() {
            let key: String = k.extract()?;
            let f = || -> PyResult<f64> {
                v.extract::<f64>()
                    .map_err(|_| PyTypeError::new_err(format!("with_: {key} must be a number")))
            };
            match key.as_str() {
                "gravity" => p.gravity = f()?,
                "base_radius" => p.base_radius = f()?,
                "platform_radius" => p.platform_radius = f()?,
                "lower_link_length" => p.lower_link_length = f()?,
                "upper_link_length" => p.upper_link_length = f()?,
                "lower_link_mass" => p.lower_link_mass = f()?,
                "lower_link_com_distance" => p.lower_link_com_distance = f()?,
                "lower_link_inertia" => p.lower_link_inertia = f()?,
                "upper_link_mass" => p.upper_link_mass = f()?,
                "upper_link_com_distance" => p.upper_link_com_distance = f()?,
                "upper_link_inertia" => p.upper_link_inertia = f()?,
                "platform_mass" => p.platform_mass = f()?,
                "platform_com_offset" => p.platform_com_offset = f()?,
                "platform_inertia" => p.platform_inertia = triple(&v, "with_: platform_inertia")?,
                "payload_mass" => payload_parts.0 = Some(f()?),
                "payload_com_offset" => payload_parts.1 = Some(f()?),
                "payload_inertia" => payload_parts.2 = Some(triple(&v, "with_: payload_inertia")?),
                "payload" => {
                    if !v.is_none() {
                        return Err(PyValueError::new_err(
                            "with_: payload accepts only None (no payload); set payload_mass, payload_com_offset and payload_inertia for one",
                        ));
                    }
                    payload = None;
                }
                "external_force" => {
                    p.external_force = if v.is_none() {
                        None
                    } else {
                        Some(triple(&v, "with_: external_force")?)
                    }
                }
                _ => {
                    return Err(PyTypeError::new_err(format!(
                        "with_: unknown parameter '{key}' (expected one of {})",
                        WITH_KEYS.join(", ")
                    )))
                }
            }
        }
        if payload_parts != (None, None, None) {
            payload = match (payload, payload_parts) {
                (Some((m, c, i)), (pm, pc, pi)) => {
                    Some((pm.unwrap_or(m), pc.unwrap_or(c), pi.unwrap_or(i)))
                }
                (None, (Some(m), Some(c), Some(i))) => Some((m, c, i)),
                (None, _) => {
                    return Err(PyValueError::new_err(
                        "with_: the model has no payload: give payload_mass, payload_com_offset and payload_inertia together",
                    ))
                }
            };
        }
        p.payload = payload;
        let inner = glue::model_from_params(&self.inner, &p).or_raise(py)?;
        Ok(PyModel { inner })
    }

    fn __repr__(&self) -> String {
        let p = glue::params(&self.inner);
        format!(
            "Model(b={}, p={}, l1={}, l2={}, payload={}, external_force={})",
            p.base_radius,
            p.platform_radius,
            p.lower_link_length,
            p.upper_link_length,
            p.payload
                .map_or("None".to_string(), |x| format!("{} kg", x.0)),
            p.external_force.map_or("None".to_string(), |f| format!(
                "({}, {}, {}) N",
                f[0], f[1], f[2]
            ))
        )
    }

    /// Pickling (process pools): the model travels as its TOML text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let cls = py.get_type::<PyModel>();
        let from_toml = cls.getattr("from_toml")?;
        let args = PyTuple::new(py, [self.to_toml()])?;
        PyTuple::new(py, [from_toml, args.into_any()])
    }
}

// ---------------------------------------------------------------------------------------------
// Kinematics

/// The working mode named by a Python str: a lookup in a dict of the eight names (their
/// hashes are cached by Python, so no text is decoded), else the library's parser for the
/// error message.
fn mode_of(v: &Bound<'_, PyAny>) -> PyResult<glue::WorkingMode> {
    static MODES_BY_NAME: pyo3::sync::PyOnceLock<Py<PyDict>> = pyo3::sync::PyOnceLock::new();
    let py = v.py();
    let table = MODES_BY_NAME.get_or_try_init(py, || -> PyResult<Py<PyDict>> {
        let d = PyDict::new(py);
        for (k, name) in modes().into_iter().enumerate() {
            d.set_item(name, k)?;
        }
        Ok(d.unbind())
    })?;
    if let Ok(Some(k)) = table.bind(py).get_item(v) {
        return Ok(glue::all_modes()[k.extract::<usize>()?]);
    }
    let text: String = v
        .extract()
        .map_err(|_| PyTypeError::new_err("mode: expected a str such as 'ooo'"))?;
    glue::parse_mode(&text).or_raise(py)
}

/// The eight working modes in the order of `ik`'s second axis.
fn modes() -> Vec<String> {
    glue::all_modes().iter().map(|m| m.to_string()).collect()
}

/// Inverse kinematics of task coordinates x = (O7z, ψx, ψy) (m, rad, rad), shape (3,) or
/// (N, 3). Returns (theta, phi, mask): θ and φ (rad) of all eight working modes, shape
/// (N, 8, 3) in the order of `rrs3.MODES`, NaN where out of reach, and the boolean mask of the
/// solutions that exist, shape (N, 8); with `mode="ooo"` (three letters) shapes (N, 3) and
/// (N,). A 1-D x drops the N axis.
#[pyfunction]
#[pyo3(signature = (model, x, mode=None))]
fn ik<'py>(
    py: Python<'py>,
    model: &PyModel,
    x: &Bound<'py, PyAny>,
    mode: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let x = rows(x, "x", 3, true)?;
    let m = &model.inner;
    let n = x.n();
    let xs = x.slice();
    let mode = match mode.filter(|v| !v.is_none()) {
        Some(v) => Some(mode_of(v)?),
        None => None,
    };
    match mode {
        Some(mode) if x.batch.is_none() => {
            // One pose, one mode: the cheapest path (no row buffers).
            let (theta, phi, ok) = match glue::ik_mode(m, &x.row::<3>(0), mode) {
                Ok((t, p)) => (t, p, true),
                Err(_) => ([f64::NAN; 3], [f64::NAN; 3], false),
            };
            PyTuple::new(
                py,
                [
                    small_array(py, &theta),
                    small_array(py, &phi),
                    array_out(py, vec![ok], &[]),
                ],
            )
        }
        Some(mode) => {
            // Per row: theta (3), phi (3), reachable flag (1).
            let out = for_rows(py, n, 7, |k, row| {
                let xk = [xs[3 * k], xs[3 * k + 1], xs[3 * k + 2]];
                match glue::ik_mode(m, &xk, mode) {
                    Ok((t, p)) => {
                        row[..3].copy_from_slice(&t);
                        row[3..6].copy_from_slice(&p);
                        row[6] = 1.0;
                    }
                    Err(_) => row.fill(f64::NAN),
                }
                Ok(())
            })
            .or_raise(py)?;
            let (theta, phi, mask) = split(&out, 7, &[3, 3]);
            PyTuple::new(
                py,
                [
                    array_out(py, theta, &out_shape(x.batch, &[3])),
                    array_out(py, phi, &out_shape(x.batch, &[3])),
                    array_out(py, mask, &out_shape(x.batch, &[])),
                ],
            )
        }
        None => {
            let out = for_rows(py, n, 56, |k, row| {
                let xk = [xs[3 * k], xs[3 * k + 1], xs[3 * k + 2]];
                match glue::ik_all(m, &xk) {
                    Ok(sols) => {
                        for (j, (t, p)) in sols.iter().enumerate() {
                            row[3 * j..3 * j + 3].copy_from_slice(t);
                            row[24 + 3 * j..24 + 3 * j + 3].copy_from_slice(p);
                            row[48 + j] = 1.0;
                        }
                    }
                    Err(_) => row.fill(f64::NAN),
                }
                Ok(())
            })
            .or_raise(py)?;
            let (theta, phi, mask) = split(&out, 56, &[24, 24]);
            PyTuple::new(
                py,
                [
                    array_out(py, theta, &out_shape(x.batch, &[8, 3])),
                    array_out(py, phi, &out_shape(x.batch, &[8, 3])),
                    array_out(py, mask, &out_shape(x.batch, &[8])),
                ],
            )
        }
    }
}

/// Splits rows of `width` into two float blocks of `sizes` and a boolean tail (1.0 = true).
fn split(out: &[f64], width: usize, sizes: &[usize; 2]) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let n = out.len() / width;
    let (a, b) = (sizes[0], sizes[1]);
    let mut first = Vec::with_capacity(n * a);
    let mut second = Vec::with_capacity(n * b);
    let mut flags = Vec::with_capacity(n * (width - a - b));
    for row in out.chunks_exact(width) {
        first.extend_from_slice(&row[..a]);
        second.extend_from_slice(&row[a..a + b]);
        flags.extend(row[a + b..].iter().map(|&v| v == 1.0));
    }
    (first, second, flags)
}

/// One assembly mode of forward kinematics.
#[pyclass(name = "Assembly", module = "rrs3", frozen)]
struct PyAssembly {
    /// O7, the platform centre (m, base frame), shape (3,).
    #[pyo3(get)]
    o7: Py<PyAny>,
    /// (ψx, ψy, ψz) (rad), shape (3,).
    #[pyo3(get)]
    psi: Py<PyAny>,
    /// Task coordinates x = (O7z, ψx, ψy) (m, rad, rad), shape (3,).
    #[pyo3(get)]
    x: Py<PyAny>,
    /// Upper link angles φ (rad), shape (3,).
    #[pyo3(get)]
    phi: Py<PyAny>,
    /// max |(|S_i − S_k|² − 3p²)| on the refined sphere centres (m²).
    #[pyo3(get)]
    residual: f64,
    /// Working mode ("ooo", ...), None when a leg is exactly stretched or folded.
    #[pyo3(get)]
    mode: Option<String>,
}

#[pymethods]
impl PyAssembly {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Assembly(o7={}, psi={}, phi={}, residual={:e}, mode={:?})",
            self.o7.bind(py),
            self.psi.bind(py),
            self.phi.bind(py),
            self.residual,
            self.mode
        )
    }
}

/// Forward kinematics of the active joint angles θ (rad, shape (3,)): every real assembly
/// mode, each an `Assembly` with o7 (m), psi (rad), x, phi (rad), residual (m²) and mode.
/// Raises UnreachableError when no assembly mode exists.
#[pyfunction]
fn fk<'py>(
    py: Python<'py>,
    model: &PyModel,
    theta: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyList>> {
    let theta = rows(theta, "theta", 3, false)?.row::<3>(0);
    let sols = glue::fk(&model.inner, &theta).or_raise(py)?;
    let items: Vec<PyAssembly> = sols
        .into_iter()
        .map(|s| PyAssembly {
            o7: array_out(py, s.o7.to_vec(), &[3]).unbind(),
            psi: array_out(py, s.psi.to_vec(), &[3]).unbind(),
            x: array_out(py, vec![s.o7[2], s.psi[0], s.psi[1]], &[3]).unbind(),
            phi: array_out(py, s.phi.to_vec(), &[3]).unbind(),
            residual: s.residual,
            mode: s.mode,
        })
        .collect();
    PyList::new(py, items)
}

/// Rates and accelerations of task states.
#[pyclass(name = "Velocity", module = "rrs3", frozen)]
struct PyVelocity {
    /// θ̇ (rad/s).
    #[pyo3(get)]
    theta_dot: Py<PyAny>,
    /// θ̈ (rad/s²).
    #[pyo3(get)]
    theta_ddot: Py<PyAny>,
    /// φ̇ (rad/s).
    #[pyo3(get)]
    phi_dot: Py<PyAny>,
    /// φ̈ (rad/s²).
    #[pyo3(get)]
    phi_ddot: Py<PyAny>,
    /// (Ȯ7x, Ȯ7y, ψ̇z) (m/s, m/s, rad/s).
    #[pyo3(get)]
    dependent_dot: Py<PyAny>,
    /// (Ö7x, Ö7y, ψ̈z) (m/s², m/s², rad/s²).
    #[pyo3(get)]
    dependent_ddot: Py<PyAny>,
    /// Platform angular velocity ω (rad/s, base frame).
    #[pyo3(get)]
    omega: Py<PyAny>,
    /// Platform angular acceleration α (rad/s², base frame).
    #[pyo3(get)]
    alpha: Py<PyAny>,
    /// Serial singularity measure min |sin(φ − θ)| (0 = singular, 1 = best).
    #[pyo3(get)]
    serial_measure: Py<PyAny>,
    /// Parallel singularity measure (inverse condition number; 0 = singular).
    #[pyo3(get)]
    parallel_measure: Py<PyAny>,
}

/// x, ẋ, ẍ (ẍ optional: zero) as rows with the same batch.
fn task_inputs<'py>(
    x: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    x_ddot: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Rows<'py>, Rows<'py>, Option<Rows<'py>>)> {
    let x = rows(x, "x", 3, true)?;
    let xd = rows(x_dot, "x_dot", 3, true)?;
    same_batch(&x, &xd, "x_dot")?;
    let xdd = match x_ddot {
        Some(a) if !a.is_none() => {
            let r = rows(a, "x_ddot", 3, true)?;
            same_batch(&x, &r, "x_ddot")?;
            Some(r)
        }
        _ => None,
    };
    Ok((x, xd, xdd))
}

/// Task → joint rates and accelerations of states x, ẋ, ẍ (SI, shape (3,) or (N, 3); ẍ
/// default 0) in a working mode: a `Velocity` with theta_dot, theta_ddot, phi_dot, phi_ddot,
/// dependent_dot, dependent_ddot, omega, alpha (base frame) and the singularity measures.
#[pyfunction]
#[pyo3(signature = (model, x, x_dot, x_ddot=None, mode="ooo"))]
fn velocity<'py>(
    py: Python<'py>,
    model: &PyModel,
    x: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    x_ddot: Option<&Bound<'py, PyAny>>,
    mode: &str,
) -> PyResult<PyVelocity> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let (x, xd, xdd) = task_inputs(x, x_dot, x_ddot)?;
    let m = &model.inner;
    let (xs, xds) = (x.slice(), xd.slice());
    let xdds = xdd.as_ref().map(Rows::slice);
    let out = for_rows(py, x.n(), 26, |k, row| {
        let r = 3 * k..3 * k + 3;
        let get = |s: &[f64]| [s[r.start], s[r.start + 1], s[r.start + 2]];
        let acc = xdds.map_or([0.0; 3], get);
        let (v, meas) = glue::velocity(m, &get(xs), &get(xds), &acc, mode)?;
        for (j, t) in v.iter().enumerate() {
            row[3 * j..3 * j + 3].copy_from_slice(t);
        }
        row[24..26].copy_from_slice(&meas);
        Ok(())
    });
    let out = unbatched(out, x.batch).or_raise(py)?;
    let shape3 = out_shape(x.batch, &[3]);
    let shape1 = out_shape(x.batch, &[]);
    let column = |j: usize| -> Py<PyAny> {
        let v: Vec<f64> = out
            .chunks_exact(26)
            .flat_map(|r| r[3 * j..3 * j + 3].to_vec())
            .collect();
        array_out(py, v, &shape3).unbind()
    };
    let scalar = |j: usize| -> Py<PyAny> {
        let v: Vec<f64> = out.chunks_exact(26).map(|r| r[j]).collect();
        array_out(py, v, &shape1).unbind()
    };
    Ok(PyVelocity {
        theta_dot: column(0),
        theta_ddot: column(1),
        phi_dot: column(2),
        phi_ddot: column(3),
        dependent_dot: column(4),
        dependent_ddot: column(5),
        omega: column(6),
        alpha: column(7),
        serial_measure: scalar(24),
        parallel_measure: scalar(25),
    })
}

// ---------------------------------------------------------------------------------------------
// Inverse dynamics

/// Actuator torques τ (N·m, shape (3,) or (N, 3)) of states x, ẋ, ẍ (SI) by
/// "virtual-work", "lagrange" or "multibody"; with reactions=True also the spherical-joint
/// forces on the platform (N, base frame, shape (N, 3, 3), from the Lagrange multipliers).
/// Batches run on the library's parallel batch with the GIL released.
#[pyfunction]
#[pyo3(signature = (model, x, x_dot, x_ddot, method="virtual-work", mode="ooo", reactions=false))]
#[allow(clippy::too_many_arguments)]
fn inverse_dynamics<'py>(
    py: Python<'py>,
    model: &PyModel,
    x: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    x_ddot: &Bound<'py, PyAny>,
    method: &str,
    mode: &str,
    reactions: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let method = glue::parse_method(method).or_raise(py)?;
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let (x, xd, xdd) = task_inputs(x, x_dot, Some(x_ddot))?;
    let xdd = xdd.expect("x_ddot is required");
    let m = &model.inner;
    let (xs, xds, xdds) = (x.slice(), xd.slice(), xdd.slice());
    let n = x.n();
    let tau = if n == 1 {
        let t = glue::torques(m, method, &x.row(0), &xd.row(0), &xdd.row(0), mode);
        unbatched(t.map(|t| t.to_vec()).map_err(|e| e.at_index(0)), x.batch).or_raise(py)?
    } else {
        let mut tau = vec![0.0; 3 * n];
        py.detach(|| glue::torques_batch(m, method, xs, xds, xdds, mode, &mut tau))
            .or_raise(py)?;
        tau
    };
    let tau = array_out(py, tau, &out_shape(x.batch, &[3]));
    if !reactions {
        return Ok(tau);
    }
    let forces = for_rows(py, n, 9, |k, row| {
        let r = |s: &[f64]| [s[3 * k], s[3 * k + 1], s[3 * k + 2]];
        let f = glue::sphere_forces(m, &r(xs), &r(xds), &r(xdds), mode)?;
        for (i, fi) in f.iter().enumerate() {
            row[3 * i..3 * i + 3].copy_from_slice(fi);
        }
        Ok(())
    });
    let forces = unbatched(forces, x.batch).or_raise(py)?;
    let forces = array_out(py, forces, &out_shape(x.batch, &[3, 3]));
    Ok(PyTuple::new(py, [tau, forces])?.into_any())
}

/// Seconds the library's parallel inverse-dynamics batch takes for these states (the Rust
/// side of the benchmark; the states are built before the clock starts).
#[pyfunction]
#[pyo3(signature = (model, x, x_dot, x_ddot, method="virtual-work", mode="ooo"))]
fn _torques_batch_seconds<'py>(
    py: Python<'py>,
    model: &PyModel,
    x: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    x_ddot: &Bound<'py, PyAny>,
    method: &str,
    mode: &str,
) -> PyResult<f64> {
    let method = glue::parse_method(method).or_raise(py)?;
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let (x, xd, xdd) = task_inputs(x, x_dot, Some(x_ddot))?;
    let xdd = xdd.expect("x_ddot is required");
    let m = &model.inner;
    let (xs, xds, xdds) = (x.slice(), xd.slice(), xdd.slice());
    Ok(py.detach(|| glue::torques_batch_seconds(m, method, xs, xds, xdds, mode)))
}

// ---------------------------------------------------------------------------------------------
// Trajectories and simulation

/// A trajectory argument, owned: None, TOML text, a path, or waypoint rows.
enum Source {
    Default,
    Text(String),
    File(std::path::PathBuf),
    Rows(Vec<[f64; 4]>),
}

fn trajectory_source(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Source> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Source::Default);
    };
    if obj.cast::<PyString>().is_ok() || obj.hasattr("__fspath__")? {
        return Ok(match text_or_path(obj)? {
            (Some(t), _) => Source::Text(t),
            (_, Some(p)) => Source::File(p),
            _ => Source::Default,
        });
    }
    let r = rows(obj, "trajectory (waypoints t, z, psi_x, psi_y)", 4, true)?;
    Ok(Source::Rows((0..r.n()).map(|k| r.row::<4>(k)).collect()))
}

fn load_trajectory(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
) -> PyResult<glue::LibTrajectory> {
    let src = trajectory_source(obj)?;
    let src = match &src {
        Source::Default => glue::TrajectorySource::Default,
        Source::Text(t) => glue::TrajectorySource::Text(t),
        Source::File(p) => glue::TrajectorySource::File(p),
        Source::Rows(w) => glue::TrajectorySource::Waypoints(w.clone()),
    };
    glue::load_trajectory(src).or_raise(py)
}

/// An analysed trajectory: one row per sample, SI units, base frame.
#[pyclass(name = "TrajectoryResult", module = "rrs3", frozen)]
struct PyTrajectory {
    #[pyo3(get)]
    t: Py<PyAny>,
    #[pyo3(get)]
    x: Py<PyAny>,
    #[pyo3(get)]
    x_dot: Py<PyAny>,
    #[pyo3(get)]
    x_ddot: Py<PyAny>,
    #[pyo3(get)]
    dependent: Py<PyAny>,
    #[pyo3(get)]
    dependent_dot: Py<PyAny>,
    #[pyo3(get)]
    dependent_ddot: Py<PyAny>,
    #[pyo3(get)]
    theta: Py<PyAny>,
    #[pyo3(get)]
    theta_dot: Py<PyAny>,
    #[pyo3(get)]
    theta_ddot: Py<PyAny>,
    #[pyo3(get)]
    phi: Py<PyAny>,
    #[pyo3(get)]
    phi_dot: Py<PyAny>,
    #[pyo3(get)]
    phi_ddot: Py<PyAny>,
    #[pyo3(get)]
    tau_virtual_work: Py<PyAny>,
    #[pyo3(get)]
    tau_lagrange: Py<PyAny>,
    #[pyo3(get)]
    sphere_forces: Py<PyAny>,
    #[pyo3(get)]
    actuator_power: Py<PyAny>,
    #[pyo3(get)]
    power_residual: Py<PyAny>,
    #[pyo3(get)]
    serial_measure: Py<PyAny>,
    #[pyo3(get)]
    parallel_measure: Py<PyAny>,
    #[pyo3(get)]
    mode: String,
}

#[pymethods]
impl PyTrajectory {
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.t.bind(py).len()
    }
}

/// Samples and analyses a trajectory (None: the embedded default; TOML text or path; or
/// waypoint rows (t, z, ψx, ψy)) at `rate` Hz: the columns of `rrs3 trajectory`'s
/// trajectory.csv as arrays of a `TrajectoryResult`.
#[pyfunction]
#[pyo3(signature = (model, trajectory=None, rate=1000.0, mode=None))]
fn trajectory<'py>(
    py: Python<'py>,
    model: &PyModel,
    trajectory: Option<&Bound<'py, PyAny>>,
    rate: f64,
    mode: Option<&str>,
) -> PyResult<PyTrajectory> {
    let traj = load_trajectory(py, trajectory)?;
    let mode = glue::trajectory_mode(&traj, mode).or_raise(py)?;
    let m = &model.inner;
    let samples = py
        .detach(|| glue::analyse_trajectory(m, &traj, mode, rate))
        .or_raise(py)?;
    let n = samples.len();
    let vec3 = |f: &dyn Fn(&glue::TrajectorySample) -> [f64; 3]| -> Py<PyAny> {
        let v: Vec<f64> = samples.iter().flat_map(f).collect();
        array_out(py, v, &[n, 3]).unbind()
    };
    let scalar = |f: &dyn Fn(&glue::TrajectorySample) -> f64| -> Py<PyAny> {
        let v: Vec<f64> = samples.iter().map(f).collect();
        array_out(py, v, &[n]).unbind()
    };
    let a = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    let forces: Vec<f64> = samples
        .iter()
        .flat_map(|s| s.sphere_forces.iter().flat_map(&a).collect::<Vec<_>>())
        .collect();
    Ok(PyTrajectory {
        t: scalar(&|s| s.t),
        x: vec3(&|s| a(&s.x[0])),
        x_dot: vec3(&|s| a(&s.x[1])),
        x_ddot: vec3(&|s| a(&s.x[2])),
        dependent: vec3(&|s| a(&s.dependent[0])),
        dependent_dot: vec3(&|s| a(&s.dependent[1])),
        dependent_ddot: vec3(&|s| a(&s.dependent[2])),
        theta: vec3(&|s| a(&s.theta[0])),
        theta_dot: vec3(&|s| a(&s.theta[1])),
        theta_ddot: vec3(&|s| a(&s.theta[2])),
        phi: vec3(&|s| a(&s.phi[0])),
        phi_dot: vec3(&|s| a(&s.phi[1])),
        phi_ddot: vec3(&|s| a(&s.phi[2])),
        tau_virtual_work: vec3(&|s| a(&s.tau_virtual_work)),
        tau_lagrange: vec3(&|s| a(&s.tau_lagrange)),
        sphere_forces: array_out(py, forces, &[n, 3, 3]).unbind(),
        actuator_power: scalar(&|s| s.actuator_power),
        power_residual: scalar(&|s| s.power_residual),
        serial_measure: scalar(&|s| s.singularity.serial),
        parallel_measure: scalar(&|s| s.singularity.parallel),
        mode: mode.to_string(),
    })
}

/// A simulated run: one row per sample, SI units.
#[pyclass(name = "SimulationResult", module = "rrs3", frozen)]
struct PySimulation {
    #[pyo3(get)]
    t: Py<PyAny>,
    #[pyo3(get)]
    x_ref: Py<PyAny>,
    #[pyo3(get)]
    x: Py<PyAny>,
    #[pyo3(get)]
    error: Py<PyAny>,
    #[pyo3(get)]
    x_dot: Py<PyAny>,
    #[pyo3(get)]
    tau: Py<PyAny>,
    #[pyo3(get)]
    saturated: Py<PyAny>,
    #[pyo3(get)]
    completed: bool,
    #[pyo3(get)]
    stopped: Option<String>,
    #[pyo3(get)]
    plant: String,
}

#[pymethods]
impl PySimulation {
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.t.bind(py).len()
    }
}

/// Forward dynamics of a trajectory as `rrs3 simulate`: closed loop (computed-torque or pd)
/// or open loop from torque rows (t, τ1, τ2, τ3) (s, N·m), on the reduced or multibody plant.
/// Returns a `SimulationResult` (the columns of simulation.csv).
#[pyfunction]
#[pyo3(signature = (model, trajectory=None, *, controller="computed-torque", engine="reduced",
    torques=None, rate=1000.0, substeps=1, payload_error=0.0, torque_limit=None, noise_z=0.0,
    noise_psi=0.0, noise_z_dot=0.0, noise_psi_dot=0.0, seed=1, bandwidth=None, stop_error=0.05,
    stop_error_psi=None, mode=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    model: &PyModel,
    trajectory: Option<&Bound<'py, PyAny>>,
    controller: &str,
    engine: &str,
    torques: Option<&Bound<'py, PyAny>>,
    rate: f64,
    substeps: usize,
    payload_error: f64,
    torque_limit: Option<f64>,
    noise_z: f64,
    noise_psi: f64,
    noise_z_dot: f64,
    noise_psi_dot: f64,
    seed: u64,
    bandwidth: Option<f64>,
    stop_error: f64,
    stop_error_psi: Option<f64>,
    mode: Option<&str>,
) -> PyResult<PySimulation> {
    let traj = load_trajectory(py, trajectory)?;
    let mode = glue::trajectory_mode(&traj, mode).or_raise(py)?;
    let torques = match torques.filter(|t| !t.is_none()) {
        None => None,
        Some(t) => {
            let r = rows(t, "torques (rows t, tau1, tau2, tau3)", 4, true)?;
            Some((0..r.n()).map(|k| r.row::<4>(k)).collect())
        }
    };
    let options = glue::SimulateOptions {
        controller: controller.to_string(),
        engine: engine.to_string(),
        torques,
        rate_hz: rate,
        substeps,
        payload_error,
        torque_limit,
        noise: [noise_z, noise_psi, noise_z_dot, noise_psi_dot],
        seed,
        bandwidth,
        // The default of `rrs3 simulate --stop-error-psi`: 2.86°.
        stop_error: [stop_error, stop_error_psi.unwrap_or(2.86f64.to_radians())],
    };
    let m = &model.inner;
    let run = py
        .detach(|| glue::simulate(m, &traj, mode, &options))
        .or_raise(py)?;
    let s = &run.samples;
    let n = s.len();
    let a = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    let vec3 = |f: &dyn Fn(&_) -> [f64; 3]| -> Py<PyAny> {
        let v: Vec<f64> = s.iter().flat_map(f).collect();
        array_out(py, v, &[n, 3]).unbind()
    };
    Ok(PySimulation {
        t: array_out(py, s.iter().map(|x| x.t).collect(), &[n]).unbind(),
        x_ref: vec3(&|x| a(&x.reference.x)),
        x: vec3(&|x| a(&x.state.x)),
        error: vec3(&|x| a(&x.error())),
        x_dot: vec3(&|x| a(&x.state.x_dot)),
        tau: vec3(&|x| a(&x.tau)),
        saturated: array_out(py, s.iter().map(|x| x.saturated).collect(), &[n]).unbind(),
        completed: run.completed(),
        stopped: run.stopped.as_ref().map(|e| e.to_string()),
        plant: run.plant.to_string(),
    })
}

// ---------------------------------------------------------------------------------------------
// Workspace

/// Tilt capacity at height z (m): (capacity, azimuth, rays): the largest tilt (rad) usable in
/// every azimuth with the serial and parallel measures above their thresholds (and the
/// model's limits), the azimuth (rad) that bounds it, and (azimuth, capacity) of every ray,
/// shape (n_azimuth, 2).
#[pyfunction]
#[pyo3(signature = (model, z, mode="ooo", min_serial=0.2, min_parallel=0.05, n_azimuth=720))]
fn tilt_capacity<'py>(
    py: Python<'py>,
    model: &PyModel,
    z: f64,
    mode: &str,
    min_serial: f64,
    min_parallel: f64,
    n_azimuth: usize,
) -> PyResult<Bound<'py, PyTuple>> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let m = &model.inner;
    let (cap, az, rays) = py
        .detach(|| glue::tilt_capacity(m, z, mode, min_serial, min_parallel, n_azimuth))
        .or_raise(py)?;
    let n = rays.len();
    let flat: Vec<f64> = rays.iter().flat_map(|&(a, c)| [a, c]).collect();
    PyTuple::new(
        py,
        [
            cap.into_pyobject(py)?.into_any(),
            az.into_pyobject(py)?.into_any(),
            array_out(py, flat, &[n, 2]),
        ],
    )
}

// ---------------------------------------------------------------------------------------------
// MuJoCo

/// The mechanism as MuJoCo MJCF text, with its keyframe `ik_pose` at x = (O7z, ψx, ψy)
/// (m, rad, rad; default (0.9, −10°, 15°)) in `mode`.
#[pyfunction]
#[pyo3(signature = (model, x=None, mode="ooo", timestep=None))]
fn export_mjcf<'py>(
    py: Python<'py>,
    model: &PyModel,
    x: Option<&Bound<'py, PyAny>>,
    mode: &str,
    timestep: Option<f64>,
) -> PyResult<String> {
    let mode = glue::parse_mode(mode).or_raise(py)?;
    let x = match x.filter(|v| !v.is_none()) {
        Some(v) => rows(v, "x", 3, false)?.row::<3>(0),
        // The keyframe of `rrs3 export-mjcf`: z = 0.9 m, ψx = −10°, ψy = 15°.
        None => [0.9, (-10f64).to_radians(), 15f64.to_radians()],
    };
    glue::export_mjcf(&model.inner, &x, mode, timestep).or_raise(py)
}

/// The extension module `rrs3._rrs3`.
#[pymodule]
fn _rrs3(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyModel>()?;
    m.add_class::<PyAssembly>()?;
    m.add_class::<PyVelocity>()?;
    m.add_class::<PyTrajectory>()?;
    m.add_class::<PySimulation>()?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("UnreachableError", py.get_type::<UnreachableError>())?;
    m.add("SingularityError", py.get_type::<SingularityError>())?;
    m.add("MODES", PyTuple::new(py, modes())?)?;
    m.add_function(wrap_pyfunction!(ik, m)?)?;
    m.add_function(wrap_pyfunction!(fk, m)?)?;
    m.add_function(wrap_pyfunction!(velocity, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(_torques_batch_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(export_mjcf, m)?)?;
    m.add_function(wrap_pyfunction!(tilt_capacity, m)?)?;
    Ok(())
}
