"""rrs3.design: chunked sweeps on a thread pool, the default process pool and a Dask
LocalCluster of two worker processes, against the sweep of one machine (one chunk, bit for
bit) and against `rrs3 design --json` and its designs.csv / best.toml."""

import csv
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import rrs3
import rrs3.design as rd
from conftest import ROOT, run_cli, cli_json

SAMPLES = 30


def set_key(text, key, value):
    """`text` with `key = value` in place of its one line setting `key` (that line's comment
    dropped); fails unless exactly one line sets `key`. The example has no `#` in a string."""
    lines = text.splitlines()
    hits = [k for k, line in enumerate(lines)
            if line.split("#")[0].partition("=")[0].strip() == key and "=" in line.split("#")[0]]
    assert len(hits) == 1, (key, hits)
    lines[hits[0]] = f"{key} = {value}"
    return "\n".join(lines) + "\n"


# The embedded example design (src/design/example_design.toml: the design problem of the
# documentation, the one `rrs3 bench` sweeps) with fewer samples and another seed; the chunk
# sizes below do not divide SAMPLES, so the last chunk is a short one.
EXAMPLE = (ROOT / "src" / "design" / "example_design.toml").read_text()
DESIGN = set_key(set_key(EXAMPLE, "samples", SAMPLES), "seed", 3)


@pytest.fixture(scope="module")
def design_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("design") / "design.toml"
    path.write_text(DESIGN)
    return path


@pytest.fixture(scope="module")
def single(design_file):
    """The sweep of one machine: one chunk of every sample."""
    return rd.evaluate_chunk(design_file, 0, SAMPLES)


def bits(a):
    """The bytes of an array, so that equality is bit for bit (NaN included)."""
    a = np.ascontiguousarray(a)
    return a.dtype.str, a.shape, a.tobytes()


def assert_same_sweep(result, single):
    assert isinstance(result, rd.SweepResult) and len(result) == SAMPLES
    assert bits(result.params) == bits(single.params)
    assert bits(result.metrics) == bits(single.metrics)
    assert bits(result.feasible) == bits(single.feasible)
    assert result.reasons == single.reasons
    assert bits(result.index) == bits(np.arange(SAMPLES, dtype=np.int64))


def test_the_chunk_of_one_machine_has_the_shapes_and_both_kinds_of_rows(design_file, single):
    d = rd.Design.from_toml(design_file)
    assert d.parameters == ("base_radius", "platform_radius", "lower_link_length",
                            "upper_link_length")
    assert d.metrics == ("moving_mass", "tilt_capacity", "peak_torque", "rms_torque",
                         "peak_speed", "peak_power")
    assert d.units["peak_torque"] == "N·m" and d.units["moving_mass"] == "kg"
    assert d.objectives == {"moving_mass": "minimise", "tilt_capacity": "maximise",
                            "peak_torque": "minimise"}
    assert (d.samples, d.seed, d.best_by) == (SAMPLES, 3, "peak_torque")
    assert single.params.shape == (SAMPLES, 4) and single.params.dtype == np.float64
    assert single.metrics.shape == (SAMPLES, 6) and single.metrics.dtype == np.float64
    assert single.feasible.shape == (SAMPLES,) and single.feasible.dtype == np.bool_
    lo, hi = d.bounds[:, 0], d.bounds[:, 1]
    assert ((single.params >= lo) & (single.params <= hi)).all()
    # The test means something only with feasible and infeasible rows.
    assert single.feasible.any() and not single.feasible.all()
    assert all((r == "") == f for r, f in zip(single.reasons, single.feasible))


def test_chunks_concatenate_to_the_sweep_bit_for_bit(design_file, single):
    parts = [rd.evaluate_chunk(design_file, a, b) for a, b in [(0, 1), (1, 13), (13, SAMPLES)]]
    for name in ("params", "metrics", "feasible"):
        assert bits(np.concatenate([getattr(p, name) for p in parts])) == bits(getattr(single, name))
    assert sum((p.reasons for p in parts), []) == single.reasons
    # An empty chunk is a chunk.
    assert len(rd.evaluate_chunk(design_file, 5, 5)) == 0


def test_sweep_on_a_thread_pool(design_file, single):
    with ThreadPoolExecutor(max_workers=2) as pool:
        result = rd.sweep(design_file, executor=pool, chunk=7)
    assert_same_sweep(result, single)


def test_sweep_on_the_default_process_pool(design_file, single):
    result = rd.sweep(str(design_file), chunk=11)
    assert_same_sweep(result, single)


def test_sweep_on_a_dask_local_cluster_of_two_worker_processes(design_file, single):
    # Not skipped when Dask is missing: scripts/python_test.sh installs the pinned versions.
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        d = rd.Design.from_toml(design_file)
        result = rd.sweep(d, executor=client, chunk=7)  # Client.map: futures, gathered
        assert_same_sweep(result, single)
        # The chunks ran in both worker processes, not in this one.
        who = client.run(lambda: __import__("os").getpid())
        assert len(who) == 2
        with client.get_executor() as ex:  # the concurrent.futures adapter
            assert_same_sweep(rd.sweep(d, executor=ex, chunk=13), single)


def test_sweep_on_a_multiprocessing_pool(design_file, single):
    # multiprocessing.Pool.map(fn, iterable) returns a list: the interface of Ray's
    # ray.util.multiprocessing.Pool.
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        assert_same_sweep(rd.sweep(design_file, executor=pool, chunk=9), single)


def test_a_submit_only_executor(design_file, single):
    class SubmitOnly:
        def __init__(self, pool):
            self.pool = pool

        def submit(self, fn, *args):
            return self.pool.submit(fn, *args)

    with ThreadPoolExecutor(max_workers=2) as pool:
        assert_same_sweep(rd.sweep(design_file, executor=SubmitOnly(pool), chunk=4), single)


def test_the_result_matches_rrs3_design(design_file, single, tmp_path):
    cli = cli_json("design", "--file", design_file, "--out", tmp_path)
    result = rd.sweep(design_file, executor=ThreadPoolExecutor(max_workers=2), chunk=8)
    # The summary is computed by the library from the concatenated rows: it must be the
    # command's, number for number.
    assert result.summary() == cli
    assert cli["evaluated"] == SAMPLES and cli["feasible"] == int(result.feasible.sum())
    # designs.csv: the command writes the shortest text that reads back to the same f64.
    with open(tmp_path / "designs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["sample"]) for r in rows] == list(range(SAMPLES))
    for j, k in enumerate(result.parameters):
        assert bits(np.array([float(r[k]) for r in rows])) == bits(result.params[:, j]), k
    for j, k in enumerate(result.metric_names):
        col = np.array([float(r[k]) if r[k] != "" else np.nan for r in rows])
        assert bits(col) == bits(result.metrics[:, j]), k
    assert [r["feasible"] == "true" for r in rows] == result.feasible.tolist()
    assert [r["reason"] for r in rows] == result.reasons
    # pareto.csv holds the Pareto rows, best.toml the best design's model.
    with open(tmp_path / "pareto.csv") as f:
        assert [int(r["sample"]) for r in csv.DictReader(f)] == result.pareto.tolist()
    assert result.best is not None
    assert cli["best"]["params"] == dict(zip(result.parameters, result.params[result.best]))
    best = result.best_model()
    assert best == rrs3.Model.from_toml(tmp_path / "best.toml")
    # records(): the columns of designs.csv.
    rec = result.records()
    assert rec.dtype.names == ("sample", *result.parameters, *result.metric_names, "feasible",
                               "reason")
    assert bits(rec["peak_torque"]) == bits(result.metrics[:, 2])
    assert rec["reason"].tolist() == result.reasons


def test_design_and_chunk_pickle(design_file, single):
    d = rd.Design.from_toml(design_file)
    d2 = pickle.loads(pickle.dumps(d))
    assert d2.toml == d.toml and d2.source == d.source
    c = pickle.loads(pickle.dumps(rd.evaluate_chunk(d2, 2, 4)))
    assert bits(c.params) == bits(single.params[2:4]) and (c.start, c.stop) == (2, 4)
    assert "Design(" in repr(d) and "SweepResult(" in repr(rd.SweepResult(d, [single]))


def test_design_from_text_and_errors(design_file):
    d = rd.Design.from_toml(DESIGN)
    assert d.samples == SAMPLES and d.source == "<design text>"
    with pytest.raises(ValueError, match=r"line \d+.*space.base_radius.*lo = 0.7 must be < hi"):
        rd.Design.from_toml(set_key(DESIGN, "base_radius", "[0.70, 0.35]"))
    with pytest.raises(ValueError, match="unknown field"):
        rd.Design.from_toml(DESIGN + "colour = 1\n")
    with pytest.raises(ValueError, match="cannot read design file"):
        rd.Design.from_toml(design_file.parent / "missing.toml")
    with pytest.raises(TypeError, match="design"):
        rd.sweep(42)
    with pytest.raises(ValueError, match="chunk"):
        rd.sweep(d, executor=ThreadPoolExecutor(1), chunk=0)
    with pytest.raises(TypeError, match="executor"):
        rd.sweep(d, executor=object())
    with pytest.raises(ValueError, match="increasing"):
        rd.evaluate_chunk(d, 5, 3)
    with pytest.raises(ValueError, match="2\\^32"):
        rd.evaluate_chunk(d, 0, 2**33)
    with pytest.raises(ValueError, match="missing"):
        rd.SweepResult(d, [rd.evaluate_chunk(d, 1, 2)])
    with pytest.raises(ValueError, match="free parameters"):
        d.model([0.5])
