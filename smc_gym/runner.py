"""Where jobs run: worker processes on this machine, or a Ray cluster.

A :class:`Job` is a pure function of its arguments: a module-level function,
picklable arguments (task, scenario or sweep level, policy factory or checkpoint
path, and the seeds it needs) and a human-readable label naming its cell. The
backend decides only *where* a job runs, never *what* it computes:
:func:`run_jobs` returns the results in job order, not completion order, and a
job carries its own seeds, so the results are the same for ``local`` with one
worker, ``local`` with many, and ``ray`` on any cluster.

Backends:

- ``"local"`` (the default, no extra dependency): worker processes through
  :mod:`concurrent.futures`; one worker runs the jobs here, in this process.
  On Linux the workers are forked from a server process that imported the
  package's heavy modules once (:func:`worker_context`); elsewhere they are
  spawned (fresh interpreters). Either way they import the script's main
  module, so a script that runs jobs with several workers keeps its top level
  under ``if __name__ == "__main__":``.
- ``"ray"`` (``pip install -e ".[ray]"``): each job is a Ray task. Ray is
  imported only when this backend runs, and the job function is decorated with
  ``ray.remote`` here, at the call site, so nothing else in the package knows
  about Ray.

Failure contract: if any job fails, :func:`run_jobs` raises :class:`JobError`
naming the job's label and the original exception, and returns nothing, not
even the results of the jobs that succeeded. A caller writes its output files
only after :func:`run_jobs` has returned, so a failed run never leaves partial
results over earlier ones. A worker process that dies mid-job (killed, out of
memory, a crash in native code) is retried up to ``max_retries`` times by both
backends before the run fails.

Resuming: with ``store=`` (a :class:`smc_gym.jobstore.JobStore`),
:func:`run_jobs` keeps each job's result as it finishes (here, in the calling
process, as results arrive from either backend) under a key of the job's
function, arguments, ``inputs`` and the package version, and runs only the
jobs whose key is not kept. Because a job is a pure function of that key, the
results are the same as a run that was never interrupted, whichever backend ran
which part.

Multi-seed training: :func:`training_jobs` builds one job per seed, each
setting its own number of torch threads in the worker.
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing
import os
import pickle
import signal
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .extras import require

if TYPE_CHECKING:
    from .jobstore import JobStore

BACKENDS = ("local", "ray")

# Ray's own default for tasks; the local backend uses the same number.
DEFAULT_MAX_RETRIES = 3


@dataclass(frozen=True)
class Job:
    """One unit of work: ``fn(*args, **kwargs)``.

    Attributes:
        fn: a module-level function (so that it pickles by reference).
        args, kwargs: its picklable arguments; they must include every seed the job uses.
        label: the job's cell in words, e.g. ``"task=square policy=lqr scenario=mismatch seeds=1000..1019"``;
            errors name it.
        cpus: CPU cores the job occupies (e.g. its torch threads); Ray reserves that many per job,
            and the local backend runs ``cores // cpus`` jobs at once when ``workers`` is not given.
        cost: a relative running time, only for scheduling: the costliest jobs start first so
            that the workers finish together. It never changes a result or the result order.
        inputs: the files or folders the job reads whose content decides its result (a
            checkpoint folder): a kept result (:mod:`smc_gym.jobstore`) is reused only while
            they hold the same bytes.
    """

    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""
    cpus: int = 1
    cost: float = 1.0
    inputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise TypeError(f"fn must be callable, got {self.fn!r}")
        if not isinstance(self.args, tuple):
            raise TypeError(f"args must be a tuple, got {type(self.args).__name__}")
        if not isinstance(self.kwargs, Mapping):
            raise TypeError(f"kwargs must be a mapping, got {type(self.kwargs).__name__}")
        if not isinstance(self.label, str):
            raise TypeError(f"label must be a str, got {type(self.label).__name__}")
        _check_count("cpus", self.cpus)
        if isinstance(self.cost, bool) or not isinstance(self.cost, (int, float)):
            raise TypeError(f"cost must be a number, got {type(self.cost).__name__}")
        if not isinstance(self.inputs, tuple) or not all(isinstance(p, str) for p in self.inputs):
            raise TypeError(f"inputs must be a tuple of path strings, got {self.inputs!r}")

    def run(self) -> Any:
        return self.fn(*self.args, **self.kwargs)


class JobError(RuntimeError):
    """A job failed; names its cell and the original exception.

    Attributes:
        label: the failed job's label.
        cause_type: the original exception's class name (e.g. ``"ValueError"``), or the
            reason a worker process was lost.
        cause_message: the original exception's message.
    """

    def __init__(self, label: str, cause_type: str, cause_message: str) -> None:
        super().__init__(f"job [{label}] failed: {cause_type}: {cause_message}")
        self.label = label
        self.cause_type = cause_type
        self.cause_message = cause_message

    def __reduce__(self) -> tuple[Any, ...]:
        return (JobError, (self.label, self.cause_type, self.cause_message))


def run_jobs(jobs: Iterable[Job], backend: str = "local", workers: int | None = None, address: str | None = None,
             progress: bool = False, desc: str = "jobs", max_retries: int = DEFAULT_MAX_RETRIES,
             on_result: Callable[[int, Any], None] | None = None, store: JobStore | None = None) -> list[Any]:
    """Run ``jobs`` and return their results in job order.

    Args:
        jobs: the jobs.
        backend: ``"local"`` (worker processes on this machine) or ``"ray"``.
        workers: how many jobs run at once. ``local``: worker processes (1, or a single job,
            runs in this process); default ``os.cpu_count() // max cpus``. ``ray``: the CPUs of the
            Ray runtime started for the run; on a runtime that already exists (an ``address``,
            or Ray initialised by the caller), at most this many jobs in flight; default all.
        address: ``ray`` only: the cluster to join (``"auto"``: the one ``ray start`` runs on
            this machine). Default: the ``RAY_ADDRESS`` environment variable, else a local Ray
            runtime started for this run and shut down after it. If the caller has already
            called ``ray.init``, that runtime is used.
        progress: show a progress bar (tqdm, on stderr) over completed jobs.
        desc: the progress bar's description.
        max_retries: how many times a job whose worker process died is run again.
            A job that raises is never retried: it would raise again.
        on_result: called here, in this process, with ``(job index, result)`` as each job
            finishes, in completion order (first, in job order, those ``store`` kept): for live
            progress messages only. The returned list is what a caller keeps and writes.
        store: where finished jobs' results are kept (:class:`smc_gym.jobstore.JobStore`): a job
            whose result it keeps does not run (its kept result is returned), and every job that
            runs is kept there as it finishes, so that a run stopped midway can resume.

    Raises:
        JobError: a job raised, or its worker process died more than ``max_retries`` times;
            names the job's label. No results are returned (``store`` keeps those that finished).
    """
    jobs = list(jobs)
    for k, job in enumerate(jobs):
        if not isinstance(job, Job):
            raise TypeError(f"jobs[{k}] must be a Job, got {type(job).__name__}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if workers is not None:
        _check_count("workers", workers)
    if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
        raise ValueError(f"max_retries must be an integer >= 0, got {max_retries!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for the ray backend only, got address={address!r} with backend={backend!r}")
    if address is not None and (not isinstance(address, str) or not address):
        raise ValueError(f"address must be a non-empty str such as 'auto' or 'host:6379', got {address!r}")
    if on_result is not None and not callable(on_result):
        raise TypeError(f"on_result must be callable or None, got {on_result!r}")
    if not jobs:
        return []
    results: list[Any] = [None] * len(jobs)
    keys, todo = _reuse_kept(jobs, store, results, on_result)
    if not todo:
        return results
    run = [jobs[k] for k in todo]
    with _progress_bar(len(run), progress, desc) as advance:
        done = _run_local(run, workers, max_retries) if backend == "local" else \
            _run_ray(run, workers, address, max_retries)
        for i, result in done:
            k = todo[i]
            results[k] = result
            if store is not None:
                store.save(keys[k], jobs[k], result)
            advance()
            if on_result is not None:
                on_result(k, result)
    return results


def _reuse_kept(jobs: list[Job], store: JobStore | None, results: list[Any],
                on_result: Callable[[int, Any], None] | None) -> tuple[list[str], list[int]]:
    """Fill ``results`` with what ``store`` keeps; the jobs' keys and the indices of those left to run."""
    if store is None:
        return [], list(range(len(jobs)))
    keys = [store.key(job) for job in jobs]
    todo = []
    for k, key in enumerate(keys):
        found, results[k] = store.load(key)
        if not found:
            todo.append(k)
        elif on_result is not None:
            on_result(k, results[k])
    return keys, todo


def schedule_order(jobs: Sequence[Job]) -> list[int]:
    """Job indices, costliest first (ties in job order)."""
    return sorted(range(len(jobs)), key=lambda k: -jobs[k].cost)


# --- local backend --------------------------------------------------------------------------------


def _run_local(jobs: list[Job], workers: int | None, max_retries: int) -> Iterator[tuple[int, Any]]:
    if workers is None:
        workers = max(1, (os.cpu_count() or 1) // max(job.cpus for job in jobs))
    order = schedule_order(jobs)
    if workers == 1 or len(jobs) == 1:
        for k in order:
            yield k, _run_here(jobs[k])
        return
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending, deaths = order, 0
    while pending:
        # A dead worker breaks the whole pool: every unfinished job fails with BrokenProcessPool and
        # the pool cannot say which job's process died. Rerun the unfinished ones in a new pool.
        broken: list[int] = []
        reason = ""
        with _pool(workers, len(pending)) as pool:
            try:
                futures = {pool.submit(_run_pickled, _pickle_job(jobs[k])): k for k in pending}
            except BrokenProcessPool as exc:  # a kept pool whose worker died before these jobs came
                futures, broken, reason = {}, list(pending), str(exc)
            for future in as_completed(futures):
                k = futures[future]
                try:
                    result = pickle.loads(future.result())
                except BrokenProcessPool as exc:
                    broken.append(k)
                    reason = str(exc)
                    continue
                except Exception as exc:
                    # The jobs already running finish (the pool joins its workers); no new one starts.
                    for other in futures:
                        other.cancel()
                    raise JobError(jobs[k].label, type(exc).__name__, str(exc)) from exc
                yield k, result
            if broken:
                _renew_if_kept(pool)
        if broken:
            deaths += 1
            if deaths > max_retries:
                labels = "; ".join(jobs[k].label for k in sorted(broken))
                raise JobError(labels, "WorkerDied",
                               f"a worker process died {deaths} times (max_retries={max_retries}) while one of "
                               f"these {len(broken)} unfinished jobs was running ({reason})")
        retry = set(broken)
        pending = [k for k in order if k in retry]


# The pool that local_workers keeps: its number of workers -> the pool (at most one entry).
_KEPT_POOLS: dict[int, Any] = {}


def _new_pool(workers: int) -> Any:
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=worker_context())


# Imported once by the forkserver that forks the local workers: the script's main module (which spawn
# imports in every worker) and what the package's jobs import (smc_gym.worker_preload).
WORKER_PRELOAD: tuple[str, ...] = ("__main__", "smc_gym.worker_preload")


def worker_context() -> Any:
    """The :mod:`multiprocessing` context the local workers start from.

    Never a fork of this process: forking a process that runs threads (Ray's, torch's OpenMP
    pool, tqdm's) can deadlock the child. On Linux, ``forkserver``: a fresh interpreter,
    started by the first pool and kept until this process exits, imports
    :data:`WORKER_PRELOAD` once and forks every worker from there, so that a worker starts
    with torch, the env kernel and the plotting loaded instead of importing them itself
    (:mod:`smc_gym.worker_preload`, about 3 s of CPU per worker). Elsewhere (macOS, where
    forking system frameworks is unsafe, and Windows), ``spawn``: each worker a fresh
    interpreter. Jobs compute the same either way.

    The forkserver keeps the environment variables of the moment it started (a worker gets
    this process's working folder and ``sys.path`` at its own start, as with spawn); a
    forkserver that this process had started before, with other preloads, is used as it is.
    """
    if not sys.platform.startswith("linux") or "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(WORKER_PRELOAD))
    global _STOP_REGISTERED
    if not _STOP_REGISTERED:
        atexit.register(_stop_forkserver)
        _STOP_REGISTERED = True
    return context


_STOP_REGISTERED = False


def _stop_forkserver() -> None:
    # At exit, once the pools have let their workers go (the forkserver has reaped them): this
    # process waits for the forkserver, so that the CPU time of the server and of the workers it
    # forked counts in this process's (getrusage, /usr/bin/time), as spawned workers' did. Left
    # alone, the server would exit a moment later, unwaited for, its CPU time counted nowhere.
    # Killed rather than asked to stop: its interpreter's teardown (torch's) took 1-2 s of CPU
    # for nothing; it has no work of its own, nor anything to flush. The stop itself (closing the
    # pipe, reaping, forgetting the address) is CPython's, used by its own tests.
    from multiprocessing import forkserver

    server = forkserver._forkserver
    pid = getattr(server, "_forkserver_pid", None)
    stop = getattr(server, "_stop", None)
    if pid is None or stop is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    stop()


@contextlib.contextmanager
def _pool(workers: int, n_jobs: int) -> Iterator[Any]:
    """The pool :func:`local_workers` keeps for ``workers`` processes, else one of its own for these
    ``n_jobs`` jobs, shut down after them."""
    if workers in _KEPT_POOLS:
        yield _KEPT_POOLS[workers]
        return
    with _new_pool(min(workers, n_jobs)) as pool:
        yield pool


def _renew_if_kept(pool: Any) -> None:
    """A dead worker broke ``pool`` for good: if :func:`local_workers` keeps it, it keeps a new one instead."""
    for workers, kept in _KEPT_POOLS.items():
        if kept is pool:
            kept.shutdown(wait=False, cancel_futures=True)
            _KEPT_POOLS[workers] = _new_pool(workers)


@contextlib.contextmanager
def local_workers(workers: int) -> Iterator[None]:
    """Keep ``workers`` local worker processes for every :func:`run_jobs` call inside the block that runs on
    them (``backend="local"``, the same ``workers``), instead of a new pool for each call.

    The processes start once: a second batch of jobs (e.g. the figures after the rollouts) finds them
    with their modules imported and their caches (loaded checkpoints) filled, instead of starting and
    importing anew. Results never depend on this: jobs are pure functions of their arguments.
    ``workers=1`` keeps nothing (such runs stay in this process). The block's end waits for the jobs
    still running (e.g. the rest of a failed run).
    """
    _check_count("workers", workers)
    if _KEPT_POOLS:
        raise RuntimeError("local_workers blocks do not nest: a pool is already kept")
    if workers == 1:
        yield
        return
    _KEPT_POOLS[workers] = _new_pool(workers)
    try:
        yield
    finally:
        _KEPT_POOLS.pop(workers).shutdown(wait=True, cancel_futures=True)


def _run_here(job: Job) -> Any:
    # Pickled both ways, as a worker process would get it: a job that mutates its arguments cannot
    # change the caller's, and a job that does not pickle fails here too, not only with more workers.
    job_bytes = _pickle_job(job)
    try:
        return pickle.loads(_run_pickled(job_bytes, in_worker=False))
    except Exception as exc:
        raise JobError(job.label, type(exc).__name__, str(exc)) from exc


def _run_pickled(job_bytes: bytes, in_worker: bool = True) -> bytes:
    """What every backend runs: one job in, its result out, both as plain pickles.

    Module level, so that worker processes and Ray import it by reference. Ray's own serialiser
    would hand numpy arrays over as read-only views of its shared-memory store (in the job's
    arguments and in its result, the latter unsafe after ``ray.shutdown()``); plain pickle on
    every backend gives a job the same objects wherever it runs. In a worker (``in_worker``),
    the job's compiled env kernel uses at most ``job.cpus`` threads."""
    job = pickle.loads(job_bytes)
    if in_worker:
        _limit_kernel_threads(job.cpus)
    return pickle.dumps(job.run(), protocol=pickle.HIGHEST_PROTOCOL)


def _limit_kernel_threads(threads: int) -> None:
    # Workers share the machine's cores: a worker whose kernel ran on every core would make
    # the workers wait for each other's threads (smc_gym.kernel.ThreadChoice). Set for the
    # thread that runs the job (numba's setting is per thread) and for every job anew: Ray
    # reuses a worker for jobs of different widths.
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


# --- ray backend ----------------------------------------------------------------------------------


def _run_ray(jobs: list[Job], workers: int | None, address: str | None,
             max_retries: int) -> Iterator[tuple[int, Any]]:
    with require("ray", 'backend="ray"'):
        import ray
    address = address if address is not None else os.environ.get("RAY_ADDRESS") or None
    started_here = not ray.is_initialized()
    if not started_here and address is not None:
        raise ValueError(f"Ray is already initialised in this process; run without an address to use it, "
                         f"got address={address!r}")
    if started_here:
        if address is None:
            # "local", not None: with no address Ray would join a cluster that ``ray start`` left
            # running on this machine; the contract is a runtime of our own.
            ray.init(address="local", num_cpus=workers, include_dashboard=False)
            in_flight = len(jobs)
        else:
            ray.init(address=address)
            in_flight = workers or len(jobs)
    else:
        in_flight = workers or len(jobs)
    try:
        _check_ray_fits(ray, jobs)
        yield from _ray_wait_in_order(ray, jobs, in_flight, max_retries)
    finally:
        if started_here:
            ray.shutdown()


def _pickle_job(job: Job) -> bytes:
    try:
        return pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        raise TypeError(f"job [{job.label}] cannot be pickled (its fn must be a module-level function and its "
                        f"arguments picklable): {type(exc).__name__}: {exc}") from exc


def _check_ray_fits(ray: Any, jobs: list[Job]) -> None:
    # Ray would wait forever for a node with enough cores; say so at once instead.
    cores = ray.cluster_resources().get("CPU", 0)
    widest = max(jobs, key=lambda job: job.cpus)
    if widest.cpus > cores:
        raise ValueError(f"job [{widest.label}] needs cpus={widest.cpus} but the Ray runtime has {cores:g} CPUs")


def _ray_wait_in_order(ray: Any, jobs: list[Job], in_flight: int, max_retries: int) -> Iterator[tuple[int, Any]]:
    # The decoration happens here, at the call site: the library stays importable without Ray.
    remote = ray.remote(_run_pickled)
    queue = schedule_order(jobs)
    running: dict[Any, int] = {}

    def submit() -> None:
        while queue and len(running) < in_flight:
            k = queue.pop(0)
            ref = remote.options(num_cpus=jobs[k].cpus, max_retries=max_retries, retry_exceptions=False,
                                 name=jobs[k].label[:200] or "job").remote(_pickle_job(jobs[k]))
            running[ref] = k

    submit()
    try:
        while running:
            (ref,), _ = ray.wait(list(running), num_returns=1)
            k = running.pop(ref)
            try:
                result = pickle.loads(ray.get(ref))
            except ray.exceptions.RayTaskError as exc:
                # The job raised: Ray wraps the original exception, which is in ``cause``.
                cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                raise JobError(jobs[k].label, type(cause).__name__, str(cause)) from cause
            except ray.exceptions.RayError as exc:
                # The worker (or node) died more than max_retries times, or the task was lost.
                raise JobError(jobs[k].label, type(exc).__name__, str(exc)) from exc
            yield k, result
            submit()
    finally:
        for ref in running:
            ray.cancel(ref, force=True)


# --- multi-seed training --------------------------------------------------------------------------


def training_jobs(train: Callable[..., Any], seeds: Iterable[int], threads: int = 1, label: str = "train",
                  **kwargs: Any) -> list[Job]:
    """One job per training seed: ``train(seed=seed, **kwargs)`` with ``threads`` torch threads.

    Each job calls ``torch.set_num_threads(threads)`` itself, in its worker, before training,
    and declares ``cpus=threads``; so on a 2-core machine ``threads=1`` runs two seeds side by
    side without oversubscribing the cores (torch would otherwise start one thread per core in
    each run). The training script (:mod:`smc_gym.training.train`) uses it like this
    (``train_seed`` a module-level function that trains one seed into its own output folder
    and returns its exit status)::

        jobs = training_jobs(train_seed, args.seeds, threads=args.threads,
                             label=f"algo={args.algo} task={args.task}", runs=runs_by_seed)
        statuses = run_jobs(jobs, backend=args.backend, workers=args.jobs, address=args.address,
                            progress=True, desc="seeds")

    Args:
        train: a module-level function taking ``seed=`` and ``kwargs``.
        seeds: the training seeds, one job each (distinct integers).
        threads: torch threads per job (>= 1).
        label: the start of each job's label; `` seed=<seed>`` is appended.
        kwargs: passed to every job's ``train`` (must be picklable).
    """
    if not callable(train):
        raise TypeError(f"train must be callable, got {train!r}")
    _check_count("threads", threads)
    seeds = list(seeds)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int):
            raise TypeError(f"seeds must be integers, got {s!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {seeds}")
    return [Job(_with_torch_threads, (train, threads), {"seed": s, **kwargs}, label=f"{label} seed={s}",
                cpus=threads) for s in seeds]


def _with_torch_threads(train: Callable[..., Any], threads: int, /, **kwargs: Any) -> Any:
    with require("rl", "training jobs"):
        import torch

    # Restored after, for the in-process case (one local worker) where this is the caller's torch.
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        return train(**kwargs)
    finally:
        torch.set_num_threads(previous)


# --- command-line flags ---------------------------------------------------------------------------


def add_backend_flags(parser: Any, what: str) -> None:
    """Add ``--backend`` and ``--address`` to an :class:`argparse.ArgumentParser`, with the
    same meaning in every script; check them with :func:`check_backend_flags`.

    Args:
        parser: the parser.
        what: the script's jobs in words, for the help text (e.g. ``"cells"``, ``"seeds"``).
    """
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help=f"where the {what} run: local worker processes or a Ray cluster; results do not "
                             "depend on it (default: local)")
    parser.add_argument("--address", default=None,
                        help="ray only: the cluster to join, e.g. auto or host:6379 (default: RAY_ADDRESS, else "
                             "a Ray runtime started for the run)")


def check_backend_flags(backend: str, address: str | None, jobs: int | None) -> None:
    """Refuse flag values that :func:`run_jobs` would refuse, in the words of the command line.

    Raises:
        ValueError: one line naming the flag (``--jobs``, ``--address``) and the value.
    """
    if jobs is not None and jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {jobs}")
    if address is not None and backend != "ray":
        raise ValueError(f"--address needs --backend ray, got --backend {backend}")
    if address is not None and not address.strip():
        raise ValueError("--address must name a cluster (auto or host:port), got an empty string")


# --- helpers --------------------------------------------------------------------------------------


def _check_count(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")


class _progress_bar:
    """A tqdm bar over ``total`` jobs (if ``show``); the context yields its ``advance``."""

    def __init__(self, total: int, show: bool, desc: str) -> None:
        self.total, self.show, self.desc = total, show, desc
        self.bar: Any = None

    def __enter__(self) -> Callable[[], None]:
        if not self.show:
            return lambda: None
        with require("study", "the runner's progress bar"):
            from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, desc=self.desc, unit="job")
        return lambda: self.bar.update(1)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()
