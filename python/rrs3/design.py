"""Design sweeps (the design file of ``rrs3 design``), split into seeded chunks that any
executor maps over its workers: a local process pool, a Dask cluster or Ray.

Sample k of a sweep is point k of an Owen-scrambled Sobol sequence seeded by the design's
``seed``, mapped onto the parameter ranges: a function of (seed, k) alone. A chunk is a range
of sample indices [start, stop), evaluated by :func:`evaluate_chunk`, so chunks evaluated
anywhere concatenate, bit for bit, to the sweep of one machine (and of ``rrs3 design``).

>>> import rrs3.design
>>> result = rrs3.design.sweep("design.toml")                      # doctest: +SKIP
>>> from dask.distributed import Client                            # doctest: +SKIP
>>> result = rrs3.design.sweep("design.toml", executor=Client("tcp://host:8786"))  # doctest: +SKIP

Units are SI: parameters are lengths (m); metrics in the units of ``Design.units``
(moving_mass kg, tilt_capacity rad, peak_torque and rms_torque N·m, peak_speed rad/s,
peak_power W).
"""

import json
import os
from typing import Any, Iterable, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _rrs3
from ._rrs3 import Design

__all__ = ["Design", "SweepChunk", "SweepResult", "evaluate_chunk", "sweep", "DEFAULT_CHUNK"]

#: Samples per chunk when ``sweep`` is not told (a few seconds of one worker's time).
DEFAULT_CHUNK = 256

#: What names a design: a Design, a path, or TOML text.
DesignLike = Union[Design, str, "os.PathLike[str]"]


def _design(design: DesignLike) -> Design:
    """A Design from a Design, a path (str or PathLike) or TOML text."""
    if isinstance(design, Design):
        return design
    if isinstance(design, (str, os.PathLike)):
        return Design.from_toml(design)
    raise TypeError(f"design: expected a Design, a path or TOML text, got {type(design).__name__}")


class SweepChunk:
    """The evaluated samples ``start``..``stop`` of a sweep (what a worker sends back).

    Attributes: ``start``, ``stop`` (sample indices, stop excluded); ``params`` float64
    (n, P), the free parameters (m) in the order of ``Design.parameters``; ``metrics``
    float64 (n, M), the measured metrics (SI, see ``Design.units``) in the order of
    ``Design.metrics``, NaN where not defined (a model that cannot be built, a motion out of
    the workspace); ``feasible`` bool (n,); ``reasons`` list of n str, why a design is
    infeasible ("" when feasible). Picklable.
    """

    __slots__ = ("start", "stop", "params", "metrics", "feasible", "reasons")

    start: int
    stop: int
    params: npt.NDArray[np.float64]
    metrics: npt.NDArray[np.float64]
    feasible: npt.NDArray[np.bool_]
    reasons: List[str]

    def __init__(self, start: int, stop: int, params: npt.NDArray[np.float64],
                 metrics: npt.NDArray[np.float64], feasible: npt.NDArray[np.bool_],
                 reasons: Iterable[str]) -> None:
        self.start, self.stop = int(start), int(stop)
        self.params, self.metrics, self.feasible = params, metrics, feasible
        self.reasons = list(reasons)

    def __len__(self):
        return self.stop - self.start

    def __getstate__(self):
        return (self.start, self.stop, self.params, self.metrics, self.feasible, self.reasons)

    def __setstate__(self, state):
        (self.start, self.stop, self.params, self.metrics, self.feasible, self.reasons) = state

    def __repr__(self):
        return f"SweepChunk(start={self.start}, stop={self.stop})"


def evaluate_chunk(design: DesignLike, start: int, stop: int) -> SweepChunk:
    """Evaluates samples ``start`` <= k < ``stop`` of the sweep of ``design`` (a Design, a path
    or TOML text), in parallel on this machine's cores with the GIL released: a
    :class:`SweepChunk`. A pure function of (design, start, stop): this is what the workers
    of :func:`sweep` run. Raises ValueError for a range outside 0..2^32 or decreasing."""
    d = _design(design)
    start, stop = int(start), int(stop)
    if start < 0 or stop < start:
        raise ValueError(f"sweep range {start}..{stop}: must be an increasing range of indices >= 0")
    params, metrics, feasible, reasons = _rrs3._sweep_chunk(d, start, stop)
    return SweepChunk(start, stop, params, metrics, feasible, reasons)


def _run_chunk(task: Tuple[Design, int, int]) -> SweepChunk:
    """One task (design, start, stop) of an executor: module level, so it pickles."""
    design, start, stop = task
    return evaluate_chunk(design, start, stop)


class SweepResult:
    """A whole sweep: every sample evaluated, the Pareto set and the best design.

    Attributes (n samples, P free parameters, M measured metrics):

    - ``design``: the :class:`Design`.
    - ``index``: int64 (n,), the sample indices 0..n-1.
    - ``parameters``: tuple of the P parameter names; ``params`` float64 (n, P) (m).
    - ``metric_names``: tuple of the M measured metric names; ``metrics`` float64 (n, M) in
      SI units (``design.units``), NaN where not defined.
    - ``feasible``: bool (n,); ``reasons``: list of n str ("" when feasible).
    - ``pareto``: int64 array of the rows of the non-dominated feasible designs of every
      objective, in row order (as ``pareto.csv``).
    - ``best``: the row of the best feasible design by ``design.best_by`` (the earliest of
      equal ones), or None when no design is feasible.

    ``records()`` gives the rows as a NumPy structured array (the columns of
    ``designs.csv``), ``summary()`` the dict that ``rrs3 design --json`` prints, and
    ``best_model()`` the model of the best design (what ``best.toml`` holds).
    """

    design: Design
    index: npt.NDArray[np.int64]
    parameters: Tuple[str, ...]
    params: npt.NDArray[np.float64]
    metric_names: Tuple[str, ...]
    metrics: npt.NDArray[np.float64]
    feasible: npt.NDArray[np.bool_]
    reasons: List[str]
    pareto: npt.NDArray[np.int64]
    best: Optional[int]

    def __init__(self, design: Design, chunks: Iterable[SweepChunk]) -> None:
        self.design = design
        chunks = sorted(chunks, key=lambda c: c.start)
        pos = 0
        for c in chunks:
            if c.start != pos:
                raise ValueError(f"chunks: samples {pos}..{c.start} are missing")
            pos = c.stop
        n, p, m = pos, len(design.parameters), len(design.metrics)
        self.index = np.arange(n, dtype=np.int64)
        self.parameters = design.parameters
        self.metric_names = design.metrics
        cat = lambda xs, shape, dtype: (np.concatenate(xs) if xs else np.empty(shape, dtype))
        self.params = np.ascontiguousarray(cat([c.params for c in chunks], (0, p), np.float64))
        self.metrics = np.ascontiguousarray(cat([c.metrics for c in chunks], (0, m), np.float64))
        self.feasible = np.ascontiguousarray(cat([c.feasible for c in chunks], (0,), np.bool_))
        self.reasons = [r for c in chunks for r in c.reasons]
        pareto, best, summary = _rrs3._sweep_summary(
            design, self.index, self.params, self.metrics, self.feasible, self.reasons)
        self.pareto = np.array(pareto, dtype=np.int64)
        self.best = best
        self._summary = summary

    def __len__(self):
        return len(self.index)

    def records(self) -> np.ndarray:
        """The rows as a structured array: ``sample`` (int64), each parameter (m), each
        measured metric (SI, NaN where undefined), ``feasible`` (bool), ``reason`` (str)."""
        width = max([1, *map(len, self.reasons)])
        dtype = ([("sample", np.int64)] + [(k, np.float64) for k in self.parameters]
                 + [(k, np.float64) for k in self.metric_names]
                 + [("feasible", np.bool_), ("reason", f"U{width}")])
        out = np.empty(len(self), dtype=dtype)
        out["sample"] = self.index
        for j, k in enumerate(self.parameters):
            out[k] = self.params[:, j]
        for j, k in enumerate(self.metric_names):
            out[k] = self.metrics[:, j]
        out["feasible"] = self.feasible
        out["reason"] = self.reasons
        return out

    def summary(self) -> dict:
        """``{"evaluated", "feasible", "pareto": [{"params", "metrics"}, ...], "best"}``, as
        ``rrs3 design --json`` prints it (SI; undefined metrics are None)."""
        return json.loads(self._summary)

    def best_model(self) -> Optional[Any]:
        """The model of the best design (masses scaled by the design's rules), or None when
        no design is feasible."""
        if self.best is None:
            return None
        return self.design.model(self.params[self.best].tolist())

    def __repr__(self):
        return (f"SweepResult(evaluated={len(self)}, feasible={int(self.feasible.sum())}, "
                f"pareto={len(self.pareto)}, best={self.best})")


def _gather(executor, results):
    """Results of an executor's map: values, or futures (Dask's Client.map) to wait for."""
    results = list(results)
    if results and not isinstance(results[0], SweepChunk):
        if hasattr(executor, "gather"):  # a Dask Client: one round trip for every future
            return list(executor.gather(results))
        return [r.result() for r in results]
    return results


def sweep(design: DesignLike, executor: Any = None, chunk: Optional[int] = None) -> SweepResult:
    """The sweep of ``design`` (a Design, a path or TOML text), as chunks of ``chunk``
    samples (default ``DEFAULT_CHUNK``) mapped over ``executor``:

    - None: a local ``concurrent.futures.ProcessPoolExecutor`` (one process per core, fresh
      interpreters: a script that calls this must guard it with
      ``if __name__ == "__main__":``, as every spawned pool needs);
    - any object with ``map(fn, iterable)``: a ``concurrent.futures`` executor (process or
      thread pool, Dask's ``client.get_executor()``), a ``multiprocessing.Pool``, Ray's
      ``ray.util.multiprocessing.Pool``, or a Dask ``distributed.Client`` (whose ``map``
      returns futures, gathered here);
    - else any object with ``submit(fn, arg)`` returning futures with ``result()``.

    The chunks run :func:`evaluate_chunk` (module-level, so it pickles); their concatenation
    equals the sweep of one machine bit for bit. Returns a :class:`SweepResult`. Relative
    ``base`` and ``trajectory`` paths of a design file are read, on each worker, from the
    file's directory as an absolute path: on several hosts it must exist on each.
    """
    d = _design(design)
    chunk = DEFAULT_CHUNK if chunk is None else int(chunk)
    if chunk < 1:
        raise ValueError(f"chunk = {chunk}: must be >= 1 sample")
    n = d.samples
    tasks = [(d, s, min(s + chunk, n)) for s in range(0, n, chunk)]
    if executor is None:
        from concurrent.futures import ProcessPoolExecutor
        import multiprocessing

        # "spawn": a fresh interpreter per worker (forking a process that runs threads, as
        # the library's thread pool does, is unsafe).
        with ProcessPoolExecutor(mp_context=multiprocessing.get_context("spawn")) as pool:
            chunks = list(pool.map(_run_chunk, tasks))
    elif hasattr(executor, "map"):
        chunks = _gather(executor, executor.map(_run_chunk, tasks))
    elif hasattr(executor, "submit"):
        chunks = [f.result() for f in [executor.submit(_run_chunk, t) for t in tasks]]
    else:
        raise TypeError("executor: expected an object with map(fn, iterable) or submit(fn, arg), "
                        f"got {type(executor).__name__}")
    return SweepResult(d, chunks)
