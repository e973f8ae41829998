"""smc_gym.jobstore: a job's key names everything that decides its result and nothing else, the same
in every process; a kept result reads back equal to the job's, types included, from data files
that hold no pickle; run_jobs with a store runs only the jobs it does not keep.

The kill-and-resume runs of the commands are in tests/test_resume.py.
"""

from __future__ import annotations

import functools
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from smc_gym.jobstore import JobStore, canonical_digest, decode, encode, input_digest, write_npz
from smc_gym.rollouts import Rollouts
from smc_gym.runner import Job, run_jobs

REPO = Path(__file__).resolve().parent.parent


def same(a, b) -> bool:
    """Equal values of the same types all the way down (arrays: dtype, shape and bits, NaN included)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, np.generic):
        return a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, float):
        return float.hex(a) == float.hex(b)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, Rollouts):
        return same(vars(a), vars(b))
    return a == b


def record_call(log: str, value: int) -> dict:
    """A job that leaves a line in ``log`` each time it runs (how the tests count runs)."""
    with open(log, "a") as f:
        f.write(f"{value}\n")
    return {"value": value, "square": np.float64(value) ** 2, "grid": np.arange(value, dtype=np.int32)}


def unwritable_result() -> object:
    return object()


# --- keys -----------------------------------------------------------------------------------------


def test_equal_values_have_one_digest_and_different_values_different_ones():
    base = {"task": "square", "levels": (0.4, 8.0), "seeds": np.arange(3), "tags": {"b", "a"}}
    assert canonical_digest(base) == canonical_digest({"task": "square", "levels": (0.4, 8.0),
                                                       "seeds": np.arange(3), "tags": {"a", "b"}})
    # Each pair differs in one thing a job could compute differently with.
    pairs = [(0.0, -0.0), (1, 1.0), (1, True), ((1, 2), [1, 2]), ({"a": 1, "b": 2}, {"b": 2, "a": 1}),
             (np.arange(3), np.arange(3, dtype=np.int32)), (np.zeros((2, 3)), np.zeros((3, 2))),
             (np.float64(1.0), 1.0), (math.nan, math.inf), ("1", 1), (None, "None"),
             (functools.partial(round, ndigits=1), functools.partial(round, ndigits=2)), (round, abs)]
    for a, b in pairs:
        assert canonical_digest(a) != canonical_digest(b), (a, b)


def test_a_key_is_the_same_in_another_process_with_other_string_hashes(tmp_path):
    """Sets of strings iterate in another order under another PYTHONHASHSEED; the key does not change.
    The jobs are real ones: an evaluation cell with a shipped checkpoint, a thesis run (a built controller)."""
    code = ("from smc_gym import report\n"
            "from smc_gym.jobstore import JobStore, canonical_digest\n"
            "named = report.factories(['smc', 'asmc', 'lqr', 'sac'], 'square')\n"
            "jobs = [report._cell_job('square', ('none',), named, 2, 1000, ())]\n"
            "jobs += report._thesis_jobs({'square': named}, 1000)[1]\n"
            f"store = JobStore({str(tmp_path)!r})\n"
            "print(canonical_digest({'x', 'y', 'z', 'w'}), *[store.key(job) for job in jobs])\n")
    outputs = set()
    for seed in ("1", "2"):
        env = {"PYTHONHASHSEED": seed, "PYTHONPATH": str(REPO), "PATH": ""}
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
        assert result.returncode == 0, result.stderr
        outputs.add(result.stdout)
    (line,) = outputs
    assert len(line.split()) == 4  # the set, the cell and the two thesis runs (smc and asmc)


def test_a_job_s_inputs_are_a_tuple_of_paths():
    with pytest.raises(TypeError, match="inputs must be a tuple of path strings, got 'models/ppo'"):
        Job(record_call, inputs="models/ppo")


def test_a_lambda_or_a_cycle_has_no_key():
    with pytest.raises(TypeError, match="lambda or a local function"):
        canonical_digest(lambda env: env)
    loop: list = []
    loop.append(loop)
    with pytest.raises(TypeError, match="cycle"):
        canonical_digest(loop)


def test_the_key_follows_the_arguments_the_inputs_content_and_the_version_not_the_label(tmp_path):
    folder = tmp_path / "ppo" / "square" / "seed0"
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(b"weights v1")
    (folder / "tensorboard").mkdir()
    store = JobStore(tmp_path / "store", version="1.0")
    job = Job(record_call, (str(tmp_path / "log"), 3), label="a", cost=1.0, inputs=(str(folder),))
    key = store.key(job)
    assert store.key(Job(record_call, (str(tmp_path / "log"), 3), label="b", cost=9.0, cpus=2,
                         inputs=(str(folder),))) == key
    assert store.key(Job(record_call, (str(tmp_path / "log"), 4), inputs=(str(folder),))) != key
    assert store.key(Job(record_call, (str(tmp_path / "log"),), {"value": 3}, inputs=(str(folder),))) != key
    assert JobStore(tmp_path / "store", version="1.1").key(job) != key
    # Training's logs beside a checkpoint are not what loading reads; the weights are.
    before = input_digest(folder)
    (folder / "tensorboard" / "events").write_bytes(b"log")
    assert input_digest(folder) == before
    (folder / "model.zip").write_bytes(b"weights v2")  # retrained in place: the same path, a new job
    assert input_digest(folder) != before
    assert JobStore(tmp_path / "store", version="1.0").key(job) != key


# --- results as data ------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_real_cell_s_result_reads_back_equal_with_its_types(tmp_path):
    """An evaluation cell (rows of numbers, the kept episodes' Rollouts, a trained policy's seeds) and a
    robustness job (rows, a region-of-attraction block): kept, read back from the file, the same values
    and types. The file is a zip of .npy arrays that opens without pickle."""
    from smc_gym import report
    from smc_gym.robustness import roa_job, sweeps_job

    named = report.factories(["smc", "sac"], "stabilise")
    jobs = [report._cell_job("stabilise", ("none", "nominal"), named, 1, 1000, ("nominal",)),
            Job(sweeps_job, ("stabilise", "lqr", (("sine-amplitude", (0.4, 48.0)),), (5000,))),
            Job(roa_job, ("roa-theta-x", "smc", 5, 0, 2, 5000))]
    store = JobStore(tmp_path)
    results = [job.run() for job in jobs]
    for job, result in zip(jobs, results):
        path = store.save(store.key(job), job, result)
        with zipfile.ZipFile(path) as archive:
            assert all(name.endswith(".npy") for name in archive.namelist())
        found, again = store.load(store.key(job))
        assert found and same(again, result), job.label
    rows, kept, *_ = results[0]  # and the per-episode metrics of the paired comparison
    assert isinstance(kept["nominal"]["sac"], Rollouts) and math.isnan(rows[0]["final_K_hat_mean"])


def test_every_kind_of_value_round_trips_and_others_are_refused():
    value = {"none": None, "flags": [True, False], "int": -3, "floats": (0.1, -0.0, math.inf, -math.inf, math.nan),
             "text": "é", "scalars": [np.float32(0.5), np.int64(7), np.bool_(True), np.str_("fall")],
             "arrays": (np.arange(6.0).reshape(2, 3), np.array(["", "cart"]), np.zeros(0, dtype=bool)),
             ("tuple", 1): {2: "non-str keys"}}
    arrays: list = []
    data = encode(value, arrays)
    assert same(decode(data, arrays), value)
    with pytest.raises(TypeError, match="holds a builtins.object"):
        encode({"x": object()}, [])
    with pytest.raises(TypeError, match="object array"):
        encode(np.array([None]), [])


def test_the_npz_writer_gives_the_same_bytes_for_the_same_arrays(tmp_path):
    arrays = {"grid/theta": np.linspace(-1, 1, 5), "grid/smc": np.eye(5, dtype=bool)}
    for name in ("a.npz", "b.npz"):
        with open(tmp_path / name, "wb") as f:
            write_npz(f, arrays)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz", allow_pickle=False) as data:
        assert set(data.files) == set(arrays) and all(same(data[k], v) for k, v in arrays.items())


# --- run_jobs with a store ------------------------------------------------------------------------


def test_run_jobs_with_a_store_runs_only_the_jobs_it_does_not_keep(tmp_path):
    log = tmp_path / "runs.log"
    jobs = [Job(record_call, (str(log), v), label=f"value={v}") for v in (1, 2, 3)]
    store = JobStore(tmp_path / "store")
    first = run_jobs(jobs, store=store, workers=1)
    assert sorted(log.read_text().split()) == ["1", "2", "3"] and len(store.keys()) == 3
    seen = []
    again = run_jobs(jobs, store=store, on_result=lambda k, r: seen.append(k))
    assert sorted(log.read_text().split()) == ["1", "2", "3"]  # nothing ran again
    assert same(again, first) and seen == [0, 1, 2]
    store.path(store.key(jobs[1])).unlink()  # as if the run had stopped before job 1 finished
    assert store.kept(jobs) == [0, 2]
    assert same(run_jobs(jobs, store=store), first)
    assert sorted(log.read_text().split()) == ["1", "2", "2", "3"]  # only the missing one ran


def test_a_store_that_does_not_reuse_runs_every_job_and_keeps_what_it_had(tmp_path):
    """A run that starts afresh: every job runs, the kept results stay (replaced by equal ones)."""
    log = tmp_path / "runs.log"
    jobs = [Job(record_call, (str(log), v)) for v in (1, 2)]
    run_jobs(jobs[:1], store=JobStore(tmp_path / "store"), workers=1)
    fresh = JobStore(tmp_path / "store", reuse=False)
    assert fresh.kept(jobs) == [0] and fresh.load(fresh.key(jobs[0])) == (False, None)
    run_jobs(jobs, store=fresh, workers=1)
    assert log.read_text().split() == ["1", "1", "2"]
    assert JobStore(tmp_path / "store").kept(jobs) == [0, 1]


def test_a_damaged_entry_is_run_again_and_a_result_the_store_cannot_write_names_its_job(tmp_path):
    log = tmp_path / "runs.log"
    job = Job(record_call, (str(log), 2), label="value=2")
    store = JobStore(tmp_path / "store")
    run_jobs([job], store=store)
    path = store.path(store.key(job))
    path.write_bytes(path.read_bytes()[:100])  # a disk that lost the end of the file
    assert store.load(store.key(job)) == (False, None)
    run_jobs([job], store=store)
    assert log.read_text().split() == ["2", "2"] and store.load(store.key(job))[0]
    with pytest.raises(TypeError, match=r"job \[unwritable\]: a job's result holds a builtins.object"):
        run_jobs([Job(unwritable_result, label="unwritable")], store=store)


def test_clear_keeps_the_named_results_and_removes_the_rest(tmp_path):
    log = tmp_path / "runs.log"
    jobs = [Job(record_call, (str(log), v)) for v in (1, 2)]
    store = JobStore(tmp_path / "store")
    run_jobs(jobs, store=store, workers=1)
    (store.folder / ".abc.npz.x1.tmp.npz").write_bytes(b"a write that was killed")
    (store.folder / "notes.txt").write_text("not the store's")
    assert store.clear(keep={store.key(jobs[0])}) == 1
    assert sorted(p.name for p in store.folder.iterdir()) == sorted([f"{store.key(jobs[0])}.npz", "notes.txt"])
    (store.folder / "notes.txt").unlink()
    assert store.clear() == 1 and not store.folder.exists()
