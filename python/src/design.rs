//! Design problems and their sweeps (`rrs3.design`): the `Design` class, the evaluation of one
//! chunk of a sweep (what a worker runs) and the summary of a concatenated sweep (Pareto rows,
//! best row, the `rrs3 design --json` summary). The executor that maps chunks over workers is
//! pure Python (`python/rrs3/design.py`).

use std::path::PathBuf;

use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use super::{array_out, glue, text_or_path, OrRaise, PyModel};

/// A validated design problem (the design file of `rrs3 design`, TOML, SI). Pickled as its
/// TOML text with the directory its relative `base` and `trajectory` paths are read from.
#[pyclass(name = "Design", module = "rrs3.design", frozen)]
pub(crate) struct PyDesign {
    inner: glue::Design,
    text: String,
    source: String,
    dir: PathBuf,
}

impl PyDesign {
    fn build(py: Python<'_>, text: String, source: String, dir: PathBuf) -> PyResult<PyDesign> {
        let inner = glue::design_from_toml(&text, &source, &dir).or_raise(py)?;
        Ok(PyDesign {
            inner,
            text,
            source,
            dir,
        })
    }
}

#[pymethods]
impl PyDesign {
    /// A design from TOML text (a str with a newline or '=') or a file path (str or
    /// PathLike); relative paths in it are taken from the file's directory (the working
    /// directory for text). Raises ValueError naming the file, line and key of a bad entry.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path_or_text: &Bound<'_, PyAny>) -> PyResult<Self> {
        match text_or_path(path_or_text)? {
            (Some(text), _) => {
                let dir = std::env::current_dir().unwrap_or_default();
                PyDesign::build(py, text, "<design text>".to_string(), dir)
            }
            (None, Some(path)) => {
                let source = path.display().to_string();
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    PyValueError::new_err(format!("{source}: cannot read design file: {e}"))
                })?;
                let parent = path.parent().map(PathBuf::from).unwrap_or_default();
                // Absolute, so that a worker in another directory reads the same files.
                let dir = std::path::absolute(&parent).unwrap_or(parent);
                PyDesign::build(py, text, source, dir)
            }
            (None, None) => unreachable!("text_or_path gives text or a path"),
        }
    }

    /// The design from the parts `__reduce__` pickles.
    #[staticmethod]
    fn _from_parts(py: Python<'_>, text: String, source: String, dir: PathBuf) -> PyResult<Self> {
        PyDesign::build(py, text, source, dir)
    }

    /// The TOML text of the design file.
    #[getter]
    fn toml(&self) -> &str {
        &self.text
    }

    /// The file the design came from ("<design text>" for text), as messages name it.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// Names of the free parameters, in the order of the columns of `params` (all lengths, m).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, glue::design_info(&self.inner).space.iter().map(|s| s.0))
    }

    /// Ranges [lo, hi] of the free parameters (m), shape (P, 2).
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let space = glue::design_info(&self.inner).space;
        let flat: Vec<f64> = space.iter().flat_map(|s| s.1).collect();
        array_out(py, flat, &[space.len(), 2])
    }

    /// Names of the measured metrics, in the order of the columns of `metrics`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(
            py,
            glue::design_info(&self.inner).metrics.iter().map(|m| m.0),
        )
    }

    /// The SI unit of each measured metric: {"moving_mass": "kg", ...}.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, unit) in glue::design_info(&self.inner).metrics {
            d.set_item(name, unit)?;
        }
        Ok(d)
    }

    /// The objectives: {"peak_torque": "minimise", ...}, in column order.
    #[getter]
    fn objectives<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, sense) in glue::design_info(&self.inner).objectives {
            d.set_item(name, sense)?;
        }
        Ok(d)
    }

    /// The objective that picks the best design.
    #[getter]
    fn best_by(&self) -> &'static str {
        glue::design_info(&self.inner).best_by
    }

    /// Number of sweep samples (`[sweep] samples`).
    #[getter]
    fn samples(&self) -> u64 {
        self.inner.samples
    }

    /// Seed of the scrambled Sobol sequence (`[sweep] seed`).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The complete model of free-parameter values `params` (m, in the order of
    /// `parameters`), with the masses scaled by the design's rules: what `best.toml` holds
    /// for the best design. Raises ModelError when it cannot be built.
    fn model(&self, py: Python<'_>, params: Vec<f64>) -> PyResult<PyModel> {
        let inner = glue::design_model(&self.inner, &params).or_raise(py)?;
        Ok(PyModel { inner })
    }

    fn __repr__(&self) -> String {
        let info = glue::design_info(&self.inner);
        format!(
            "Design(source={:?}, parameters={:?}, objectives={:?}, samples={}, seed={})",
            self.source,
            info.space.iter().map(|s| s.0).collect::<Vec<_>>(),
            info.objectives.iter().map(|s| s.0).collect::<Vec<_>>(),
            info.samples,
            info.seed
        )
    }

    /// Pickling (process pools, Dask, Ray): the TOML text, its name and its directory.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let cls = py.get_type::<PyDesign>();
        let args = (self.text.clone(), self.source.clone(), self.dir.clone()).into_pyobject(py)?;
        PyTuple::new(py, [cls.getattr("_from_parts")?, args.into_any()])
    }

    /// A deterministic token (Dask keys of `Client.map`).
    fn __dask_tokenize__(&self) -> (String, String, PathBuf) {
        (self.text.clone(), self.source.clone(), self.dir.clone())
    }
}

/// Evaluates samples start..stop of the sweep of `design` (in parallel, GIL released):
/// (params (n, P) m, metrics (n, M) SI with NaN where undefined, feasible (n,) bool,
/// reasons list of str, "" when feasible).
#[pyfunction]
pub(crate) fn _sweep_chunk<'py>(
    py: Python<'py>,
    design: &PyDesign,
    start: u64,
    stop: u64,
) -> PyResult<Bound<'py, PyTuple>> {
    let d = &design.inner;
    let rows = py
        .detach(|| glue::sweep_chunk(d, start, stop))
        .or_raise(py)?;
    let n = rows.feasible.len();
    let (np, nm) = (d.space.len(), d.measured_metrics().len());
    PyTuple::new(
        py,
        [
            array_out(py, rows.params, &[n, np]),
            array_out(py, rows.metrics, &[n, nm]),
            array_out(py, rows.feasible, &[n]),
            PyList::new(py, rows.reasons)?.into_any(),
        ],
    )
}

/// The Pareto rows (list of int), the best row (int or None) and the `rrs3 design --json`
/// summary (JSON text) of evaluated samples: index (n,) int64, params (n, P), metrics (n, M)
/// float64, feasible (n,) bool, reasons (n strings); the library's own Pareto and best.
#[pyfunction]
pub(crate) fn _sweep_summary<'py>(
    py: Python<'py>,
    design: &PyDesign,
    index: PyReadonlyArray1<'py, i64>,
    params: PyReadonlyArray2<'py, f64>,
    metrics: PyReadonlyArray2<'py, f64>,
    feasible: PyReadonlyArray1<'py, bool>,
    reasons: Vec<String>,
) -> PyResult<(Vec<usize>, Option<usize>, String)> {
    let contiguous = |ok: bool, name: &str| -> PyResult<()> {
        if ok {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!(
                "{name}: expected a C-contiguous array"
            )))
        }
    };
    contiguous(index.is_c_contiguous(), "index")?;
    contiguous(params.is_c_contiguous(), "params")?;
    contiguous(metrics.is_c_contiguous(), "metrics")?;
    contiguous(feasible.is_c_contiguous(), "feasible")?;
    let index: Vec<u64> = index
        .as_slice()?
        .iter()
        .map(|&k| u64::try_from(k))
        .collect::<Result<_, _>>()
        .map_err(|_| PyValueError::new_err("index: sample indices are >= 0"))?;
    let rows = glue::SweepRows {
        params: params.as_slice()?.to_vec(),
        metrics: metrics.as_slice()?.to_vec(),
        feasible: feasible.as_slice()?.to_vec(),
        reasons,
    };
    glue::sweep_summary(&design.inner, &index, &rows).or_raise(py)
}
