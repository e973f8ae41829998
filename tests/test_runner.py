"""The execution layer: the same jobs give the same results on every backend and
worker count, failures name their cell, and a worker that dies is retried.

Ray runs for real: one local runtime for the whole session (``ray_runtime``, in conftest.py).
The job functions are module level so that worker processes import them.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from smc_gym.runner import Job, JobError, local_workers, run_jobs, schedule_order, training_jobs

ROOT = Path(__file__).resolve().parents[1]


# --- jobs -----------------------------------------------------------------------------------------


def noisy_statistics(seed, n):
    """A job whose result depends on its seed and nothing else."""
    x = np.random.default_rng(seed).standard_normal(n)
    return {"seed": seed, "mean": float(x.mean()), "cumsum": np.cumsum(x)}


def fail_on(x, bad):
    if x == bad:
        raise ValueError(f"x={x} is the bad value")
    return x


def die_first_time(marker, value):
    """Kills its own process the first time it runs (``marker`` does not exist yet)."""
    marker = Path(marker)
    if not marker.exists():
        marker.write_text("died once")
        os._exit(17)
    return value * value


def die_always():
    os._exit(17)


def process_id(_):
    return os.getpid()


def imports_wave(_):
    """Imports a module that a new worker has not imported (not even the forkserver's preloads):
    (this process, imported before?)."""
    before = "wave" in sys.modules
    import wave  # noqa: F401

    time.sleep(0.05)  # long enough for both workers to take some of the jobs
    return os.getpid(), before


def threads_and_seed(seed, offset):
    import torch

    return torch.get_num_threads(), seed + offset


def kernel_threads_with_a_large_batch(_):
    """How many threads the compiled env kernel may use here (numba's count, after a step)."""
    import numba
    import numpy as np

    from smc_gym.vector_env import CartPoleVectorEnv

    env = CartPoleVectorEnv(600)
    env.reset(seed=0)
    env.step(np.zeros((600, 1)))
    return numba.get_num_threads()


def what_the_worker_started_with(_):
    """What this worker process had loaded before its job imported anything, its parent process,
    then torch sized to one thread by the job (as the evaluation's jobs do) and used."""
    loaded = {name: name in sys.modules for name in ("torch", "stable_baselines3", "smc_gym.report",
                                                      "smc_gym.kernel", "matplotlib.figure")}
    import torch

    torch.set_num_threads(1)
    product = float((torch.ones(64, 64) @ torch.ones(64, 64))[0, 0])
    time.sleep(0.05)  # long enough for both workers to take some of the jobs
    return os.getpid(), os.getppid(), loaded, torch.get_num_threads(), product


def threaded_kernel_equals_the_serial_one(n_envs):
    """A batch stepped on two of numba's threads and on one: (threads used, the same states?)."""
    import numba

    from smc_gym import kernel
    from smc_gym.vector_env import CartPoleVectorEnv

    states = []
    for mode in ("always", "never"):
        kernel.THREAD_CHOICE.mode = mode
        env = CartPoleVectorEnv(n_envs)
        env.reset(seed=3)
        actions = np.random.default_rng(4).uniform(-1, 1, (20, n_envs, 1))
        for a in actions:
            obs, *_ = env.step(a)
        states.append(obs)
    kernel.THREAD_CHOICE.mode = "auto"
    return numba.get_num_threads(), bool(np.array_equal(states[0], states[1]))


def _grid(n_jobs=6):
    return [Job(noisy_statistics, (1000 + k, 50), label=f"task=square seeds={1000 + k}", cost=k % 3)
            for k in range(n_jobs)]


def _assert_same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x["seed"] == y["seed"] and x["mean"] == y["mean"]
        assert x["cumsum"].tobytes() == y["cumsum"].tobytes()
        # Ordinary arrays on every backend (Ray's own serialiser would give read-only shared memory).
        assert x["cumsum"].flags.writeable and y["cumsum"].flags.writeable


# --- determinism ----------------------------------------------------------------------------------


def test_results_are_in_job_order_and_equal_to_a_direct_call(capsys):
    jobs = _grid()
    results = run_jobs(jobs, workers=1, progress=True, desc="cells")
    bar = capsys.readouterr().err
    assert "cells: 100%" in bar and "6/6" in bar
    _assert_same(results, [noisy_statistics(1000 + k, 50) for k in range(6)])
    # Costs 0,1,2,0,1,2 ran costliest first, yet the results come back in job order.
    assert schedule_order(jobs) == [2, 5, 1, 4, 0, 3]


def test_local_and_ray_give_the_same_results_for_any_worker_count(ray_runtime):
    jobs = _grid()
    one = run_jobs(jobs, workers=1)
    seen = []
    two = run_jobs(jobs, workers=2, on_result=lambda k, r: seen.append((k, r["seed"])))
    # Every job reported once, as it finished, with its own result.
    assert sorted(seen) == [(k, 1000 + k) for k in range(len(jobs))]
    on_ray = run_jobs(jobs, backend="ray")
    one_at_a_time_on_ray = run_jobs(jobs, backend="ray", workers=1)
    _assert_same(one, two)
    _assert_same(one, on_ray)
    _assert_same(one, one_at_a_time_on_ray)
    # Different seeds really gave different numbers (the comparison above could not pass by accident).
    assert len({r["mean"] for r in one}) == len(jobs)


def test_empty_job_list_runs_nothing():
    assert run_jobs([], backend="ray") == []


# --- faults ---------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_local_job_that_raises_names_its_cell(workers):
    jobs = [Job(fail_on, (k, 2), label=f"task=track policy=lqr scenario=mismatch seeds={k}") for k in range(4)]
    with pytest.raises(JobError) as info:
        run_jobs(jobs, workers=workers)
    err = info.value
    assert err.label == "task=track policy=lqr scenario=mismatch seeds=2"
    assert err.cause_type == "ValueError" and err.cause_message == "x=2 is the bad value"
    assert "task=track policy=lqr scenario=mismatch seeds=2" in str(err) and "ValueError" in str(err)
    assert isinstance(err.__cause__, ValueError)


def test_ray_job_that_raises_names_its_cell(ray_runtime):
    jobs = [Job(fail_on, (k, 1), label=f"task=square policy=ppo seeds={k}") for k in range(3)]
    with pytest.raises(JobError) as info:
        run_jobs(jobs, backend="ray")
    err = info.value
    assert err.label == "task=square policy=ppo seeds=1"
    assert err.cause_type == "ValueError" and err.cause_message == "x=1 is the bad value"


def test_ray_retries_a_worker_that_died_and_the_results_do_not_change(ray_runtime, tmp_path):
    expected = [k * k for k in range(3)]
    jobs = [Job(die_first_time, (str(tmp_path / f"marker{k}"), k), label=f"cell {k}") for k in range(3)]
    assert run_jobs(jobs, backend="ray") == expected
    # Every job's first attempt really died.
    assert all((tmp_path / f"marker{k}").read_text() == "died once" for k in range(3))


def test_ray_reports_a_worker_that_keeps_dying(ray_runtime):
    with pytest.raises(JobError) as info:
        run_jobs([Job(die_always, label="task=stabilise policy=asmc seeds=7")], backend="ray", max_retries=0)
    assert info.value.label == "task=stabilise policy=asmc seeds=7"
    assert "Worker" in info.value.cause_type or "died" in info.value.cause_message.lower()


@pytest.mark.slow
def test_local_pool_reruns_the_jobs_of_a_worker_that_died(tmp_path):
    jobs = [Job(die_first_time, (str(tmp_path / "marker"), k), label=f"cell {k}") for k in range(4)]
    assert run_jobs(jobs, workers=2) == [0, 1, 4, 9]
    assert (tmp_path / "marker").read_text() == "died once"


@pytest.mark.slow
def test_local_pool_reports_a_worker_that_keeps_dying():
    jobs = [Job(die_always, label="task=square policy=smc seeds=3")]
    jobs += [Job(fail_on, (k, -1), label=f"fine {k}") for k in range(2)]
    with pytest.raises(JobError) as info:
        run_jobs(jobs, workers=2, max_retries=1)
    err = info.value
    assert err.cause_type == "WorkerDied"
    assert "task=square policy=smc seeds=3" in err.label
    assert "died 2 times" in err.cause_message


@pytest.mark.slow
def test_kept_workers_serve_every_run_inside_the_block_with_the_same_results(tmp_path):
    outside = run_jobs(_grid(), workers=2)
    pids = [Job(process_id, (k,), label=f"pid {k}") for k in range(6)]
    wave_jobs = [Job(imports_wave, (k,), label=f"wave {k}") for k in range(8)]
    with local_workers(2):
        first = set(run_jobs(pids, workers=2))
        _assert_same(run_jobs(_grid(), workers=2), outside)
        first_wave = run_jobs(wave_jobs, workers=2)
        imported = {pid for pid, _ in first_wave}
        second = set(run_jobs(pids, workers=2))
        again = [before for pid, before in run_jobs(wave_jobs, workers=2) if pid in imported]
        # a failing job fails its run, not the block: the next run finds the same workers
        with pytest.raises(JobError, match="x=3 is the bad value"):
            run_jobs([Job(fail_on, (k, 3), label=f"cell {k}") for k in range(5)], workers=2)
        after_failure = set(run_jobs(pids, workers=2))
        # a worker that dies breaks the kept pool: its jobs rerun on new workers, which the block then keeps
        died = [Job(die_first_time, (str(tmp_path / "marker"), k), label=f"cell {k}") for k in range(4)]
        assert run_jobs(died, workers=2) == [0, 1, 4, 9]
        renewed = set(run_jobs(pids, workers=2)) | set(run_jobs(pids, workers=2))
    before = first | second | after_failure
    assert os.getpid() not in before and len(before) <= 2
    assert not all(before for _, before in first_wave)  # the workers started without it
    assert again and all(again)  # a worker keeps what an earlier run imported
    assert len(renewed) <= 2 and not renewed & before
    assert set(run_jobs(pids, workers=2)).isdisjoint(before | renewed)  # the block's end let its workers go


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forkserver is Linux's; elsewhere workers spawn")
def test_workers_are_forked_from_a_server_that_loaded_torch_the_kernel_and_the_plotting():
    from smc_gym.runner import worker_context

    assert worker_context().get_start_method() == "forkserver"
    started = run_jobs([Job(what_the_worker_started_with, (k,), label=f"job {k}") for k in range(6)], workers=2)
    pids, parents = {pid for pid, *_ in started}, {parent for _, parent, *_ in started}
    assert os.getpid() not in pids and len(pids) == 2
    assert len(parents) == 1 and os.getpid() not in parents  # both forked by one server, not by this process
    for _, _, loaded, torch_threads, product in started:
        assert all(loaded.values()), loaded
        assert torch_threads == 1 and product == 64.0  # torch's thread pool is the job's to size, and works
    # numba's threading layer starts in the worker (the server must not have started it): two
    # threads there step a batch to the bits of one thread.
    assert run_jobs([Job(threaded_kernel_equals_the_serial_one, (600,), label="threads", cpus=2)] * 2,
                    workers=2) == [(min(2, os.cpu_count() or 1), True)] * 2


def test_workers_spawn_where_the_forkserver_is_not_the_platform_s(monkeypatch):
    from smc_gym.runner import worker_context

    for platform in ("darwin", "win32"):
        monkeypatch.setattr(sys, "platform", platform)
        assert worker_context().get_start_method() == "spawn"


@pytest.mark.slow
def test_a_script_s_cpu_time_counts_its_workers(tmp_path):
    # The workers are the forkserver's children: unless the script waits for the server at its
    # exit, their CPU time is counted nowhere (not by /usr/bin/time, not by getrusage).
    resource = pytest.importorskip("resource")
    script = tmp_path / "burn.py"
    script.write_text("import time\nfrom smc_gym.runner import Job, run_jobs\n\n"
                      "def burn(seconds):\n    start = time.process_time()\n"
                      "    while time.process_time() - start < seconds:\n        pass\n\n"
                      "if __name__ == '__main__':\n    run_jobs([Job(burn, (0.5,))] * 4, workers=2)\n")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert out.returncode == 0, out.stderr
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert cpu >= 4 * 0.5


def test_kept_workers_refuse_bad_arguments_and_nesting():
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        with local_workers(0):
            pass
    with local_workers(2):
        with pytest.raises(RuntimeError, match="do not nest"):
            with local_workers(2):
                pass


# --- training seeds -------------------------------------------------------------------------------


def test_training_jobs_set_their_torch_threads_in_the_worker(ray_runtime):
    import torch

    jobs = training_jobs(threads_and_seed, [0, 1, 2], threads=1, label="algo=ppo", offset=100)
    assert [j.label for j in jobs] == ["algo=ppo seed=0", "algo=ppo seed=1", "algo=ppo seed=2"]
    assert all(j.cpus == 1 for j in jobs)
    expected = [(1, 100), (1, 101), (1, 102)]
    before = torch.get_num_threads()
    assert run_jobs(jobs, workers=1) == expected
    assert torch.get_num_threads() == before  # in-process: the caller's torch is left as it was
    assert run_jobs(jobs, backend="ray") == expected
    two = training_jobs(threads_and_seed, [5], threads=2, offset=0)
    assert two[0].cpus == 2 and run_jobs(two, backend="ray") == [(2, 5)]


def test_training_jobs_reject_bad_seeds_and_threads():
    with pytest.raises(ValueError, match="seeds must be distinct"):
        training_jobs(threads_and_seed, [1, 1])
    with pytest.raises(TypeError, match="seeds must be integers"):
        training_jobs(threads_and_seed, [1.5])
    with pytest.raises(ValueError, match="threads must be >= 1, got 0"):
        training_jobs(threads_and_seed, [1], threads=0)


# --- arguments ------------------------------------------------------------------------------------


def test_bad_arguments_name_the_argument():
    job = Job(noisy_statistics, (1, 2))
    with pytest.raises(ValueError, match="backend must be one of"):
        run_jobs([job], backend="dask")
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        run_jobs([job], workers=0)
    with pytest.raises(TypeError, match="workers must be an integer"):
        run_jobs([job], workers=2.0)
    with pytest.raises(ValueError, match="address is for the ray backend only"):
        run_jobs([job], address="auto")
    with pytest.raises(ValueError, match="max_retries must be an integer >= 0"):
        run_jobs([job], max_retries=-1)
    with pytest.raises(TypeError, match="on_result must be callable or None, got 3"):
        run_jobs([job], on_result=3)
    with pytest.raises(TypeError, match=r"jobs\[0\] must be a Job"):
        run_jobs([noisy_statistics])
    with pytest.raises(TypeError, match="args must be a tuple"):
        Job(noisy_statistics, [1, 2])
    with pytest.raises(TypeError, match="fn must be callable"):
        Job("noisy_statistics")


def add_in_place(values):
    values += 1
    return values


def test_a_job_gets_the_same_writable_arguments_on_every_backend(ray_runtime):
    jobs = [Job(add_in_place, (np.arange(3.0) * k,), label=f"k={k}") for k in range(3)]
    expected = [np.arange(3.0) * k + 1 for k in range(3)]
    for results in (run_jobs(jobs, workers=1), run_jobs(jobs, workers=2), run_jobs(jobs, backend="ray")):
        assert all(np.array_equal(r, e) for r, e in zip(results, expected))
    # No backend changed the caller's arguments, not even the in-process one.
    assert all(np.array_equal(job.args[0], np.arange(3.0) * k) for k, job in enumerate(jobs))


@pytest.mark.parametrize(("backend", "workers"), [("local", 1), ("local", 2), ("ray", 1)])
def test_a_job_that_cannot_be_pickled_is_named(ray_runtime, backend, workers):
    # In-process too: a job that runs with one worker must run with many.
    jobs = [Job(lambda: 1, label="lambda cell")] * 2
    with pytest.raises(TypeError, match=r"job \[lambda cell\] cannot be pickled"):
        run_jobs(jobs, backend=backend, workers=workers)


def test_a_job_raising_type_error_is_still_a_job_error():
    with pytest.raises(JobError, match=r"job \[cell\] failed: TypeError: "):
        run_jobs([Job(noisy_statistics, ("not a seed", 3), label="cell")], workers=1)


def test_ray_already_initialised_refuses_another_address(ray_runtime):
    with pytest.raises(ValueError, match="already initialised"):
        run_jobs([Job(noisy_statistics, (1, 2))], backend="ray", address="auto")


def test_ray_job_wider_than_the_runtime_fails_at_once(ray_runtime):
    with pytest.raises(ValueError, match="needs cpus=3 but the Ray runtime has 2 CPUs"):
        run_jobs([Job(noisy_statistics, (1, 2), label="wide", cpus=3)], backend="ray")


# --- Ray stays optional; a run joins a cluster or starts its own runtime -----------------------------


def _python(code, env=None):
    full_env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    full_env.update(PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests")]), **(env or {}))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=full_env, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_importing_the_runner_does_not_import_ray():
    assert _python("import sys, smc_gym.runner; print('ray' in sys.modules)").strip() == "False"


def test_a_run_joins_the_cluster_named_by_ray_address_else_starts_and_stops_its_own(ray_runtime):
    # One interpreter for both cases (importing Ray costs seconds). A joining job's workers import
    # only what is installed, not this test folder: stdlib jobs, C(60, k) worked by hand.
    code = ("import json, math, os, ray; from smc_gym.runner import Job, run_jobs; "
            "jobs = [Job(math.comb, (60, k), label=f'k={k}') for k in range(5)]; "
            "joined = run_jobs(jobs, backend='ray'); connected = ray.is_initialized(); "
            "del os.environ['RAY_ADDRESS']; "
            "own = run_jobs(jobs, backend='ray', workers=1); "
            "print(json.dumps([joined, connected, own, ray.is_initialized()]))")
    address = ray_runtime.get_runtime_context().gcs_address
    out = _python(code, env={"RAY_ADDRESS": address}).strip().splitlines()[-1]
    joined, still_connected, own, still_running = json.loads(out)
    assert joined == own == [1, 60, 1770, 34220, 487635]
    assert still_connected is False and still_running is False
    # The cluster outlived the run that joined it.
    assert run_jobs(_grid(1), backend="ray")[0]["mean"] == noisy_statistics(1000, 50)["mean"]


def test_workers_share_the_cores_their_kernels_use_one_thread_each(ray_runtime):
    # Two workers on two cores: a kernel on every core in each would wait for the
    # other's threads. A job of cpus=k may use k threads; the caller's own kernel is left alone.
    import numba

    before = numba.get_num_threads()
    jobs = [Job(kernel_threads_with_a_large_batch, (k,), label=f"job={k}") for k in range(2)]
    assert run_jobs(jobs, workers=2) == [1, 1]
    assert run_jobs(jobs, backend="ray") == [1, 1]
    wide = [Job(kernel_threads_with_a_large_batch, (0,), label="wide", cpus=2)]
    assert run_jobs(wide, backend="ray") == [min(2, numba.config.NUMBA_NUM_THREADS)]
    assert run_jobs(jobs, workers=1) == [before, before]  # in this process
    assert numba.get_num_threads() == before
