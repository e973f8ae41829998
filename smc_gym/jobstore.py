"""The results of finished jobs, kept on disk so that a run can resume.

A long run (the evaluation grid, the robustness study) is a list of jobs
(:class:`smc_gym.runner.Job`), each a pure function of its arguments. A
:class:`JobStore` keeps each job's result in a folder as the job finishes, one
file per job named by the job's **key**: a hash of everything that decides the
result,

* the job's function (by its module and name), its arguments and keyword
  arguments, encoded canonically (:func:`canonical_digest`: the same values give
  the same bytes in every process; a set is sorted, a float is exact);
* the content of every file under the folders the job reads (``Job.inputs``: a
  checkpoint folder), so a retrained checkpoint at the same path is a new job;
* the package: its version (``smc_gym.__version__``), a digest of its source
  files (an edited module is a new package), and the versions of Python,
  numpy, numba and torch, which can change a floating-point result.

A job whose key is not in the store runs; a kept result is reused only under
its own key, so a job with other arguments, other checkpoint files or another
package never gets it. :func:`smc_gym.runner.run_jobs` does this with
``store=``.

A kept result is data, never a pickle: an ``.npz`` file (a zip of ``.npy``
arrays, read with ``allow_pickle=False``) whose ``result`` entry is JSON
describing the value (None, bools, ints, exact floats, strings, lists, tuples,
dicts, numpy arrays and scalars, and the records of :data:`RECORD_TYPES`), its
arrays beside it. Reading it back gives a value equal to the job's, with the
same types, so the files written from it are byte-identical. Each file is
written atomically (:func:`smc_gym.io.atomic_write`): a killed run leaves whole
entries only.
"""

from __future__ import annotations

import enum
import functools
import hashlib
import importlib.metadata
import io
import json
import math
import os
import re
import sys
import types
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from .io import atomic_write
from .rollouts import Rollouts

STORE_FORMAT = 1
"""The layout of a kept result; part of every key, so a new layout never reads an old one."""

RECORD_TYPES: dict[str, type] = {"smc_gym.rollouts.Rollouts": Rollouts}
"""The classes a kept result may hold, rebuilt from their attributes (as pickle would rebuild them,
without running their ``__init__``); no other class is ever instantiated from a file."""

# Subfolders of a checkpoint folder that loading never reads: training's periodic saves and logs.
SKIPPED_INPUT_FOLDERS = frozenset({"checkpoints", "tensorboard"})

_KEY = re.compile(r"^[0-9a-f]{64}$")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the zip format's earliest date: the same bytes whenever written


# --- keys -----------------------------------------------------------------------------------------


def canonical_digest(value: Any) -> str:
    """A sha256 hex digest of ``value`` that depends on its content only, the same in every process.

    Values: None, bools, ints, floats (exact: ``-0.0``, NaN and inf included), strings, bytes,
    paths, lists, tuples, dicts (in their order, which a job may use), sets (sorted), numpy
    arrays and scalars (dtype, shape, bytes), functions, classes and methods (by module and name),
    ``functools.partial``, enums, and any other object through its pickle reduction (its class,
    constructor arguments and state, a state dict sorted by attribute).

    Raises:
        TypeError: a value that has no stable name (a lambda, a local function, an object array)
            or a cycle.
    """
    h = hashlib.sha256()
    _feed(h, value, set())
    return h.hexdigest()


def _emit(h: Any, tag: str, payload: bytes = b"") -> None:
    # Tag and length first: no two different sequences of values give the same bytes.
    h.update(tag.encode() + len(payload).to_bytes(8, "little") + payload)


def _feed(h: Any, value: Any, path: set[int]) -> None:
    kind = type(value)
    if value is None or kind in (bool, int, str):
        _emit(h, kind.__name__, repr(value).encode())
    elif kind is float:
        _emit(h, "float", float.hex(value).encode())
    elif kind is bytes:
        _emit(h, "bytes", value)
    elif isinstance(value, (np.ndarray, np.generic)):
        array = np.asarray(value)
        if array.dtype.hasobject:
            raise TypeError(f"a job's argument holds an object array, which has no stable digest: {value!r:.80}")
        _emit(h, "array" if isinstance(value, np.ndarray) else "scalar", f"{array.dtype.str}{array.shape}".encode())
        _emit(h, "data", np.ascontiguousarray(array).tobytes())
    elif isinstance(value, PurePath):
        _emit(h, "path", str(value).encode())
    elif isinstance(value, enum.Enum):
        _emit(h, "enum", f"{_global_name(kind)}.{value.name}".encode())
    elif isinstance(value, (type, types.FunctionType, types.BuiltinFunctionType, np.ufunc)):
        _emit(h, "global", _global_name(value).encode())
    else:
        _feed_composite(h, value, path)


def _feed_composite(h: Any, value: Any, path: set[int]) -> None:
    if id(value) in path:
        raise TypeError(f"a job's argument refers to itself (a cycle), which has no digest: {type(value).__name__}")
    path.add(id(value))
    try:
        if type(value) in (list, tuple):
            _feed_items(h, type(value).__name__, value, path)
        elif type(value) is dict:
            _feed_items(h, "dict", list(value.items()), path)  # (key, value) tuples, in order
        elif isinstance(value, (set, frozenset)):
            _emit(h, "set", "".join(sorted(canonical_digest(v) for v in value)).encode())
        elif isinstance(value, functools.partial):
            _feed_items(h, "partial", [value.func, value.args, dict(sorted(value.keywords.items()))], path)
        elif isinstance(value, types.MethodType):
            _feed_items(h, "method", [value.__self__, value.__func__.__name__], path)
        else:
            _feed_items(h, f"object {_global_name(type(value))}", _reduction(value), path)
    finally:
        path.discard(id(value))


def _feed_items(h: Any, tag: str, items: Iterable[Any], path: set[int]) -> None:
    items = list(items)
    _emit(h, tag, str(len(items)).encode())
    for item in items:
        _feed(h, item, path)


def _reduction(value: Any) -> list[Any]:
    """What pickle would save for ``value`` (constructor, arguments, state, items), a state dict sorted."""
    reduced = value.__reduce_ex__(4)
    if isinstance(reduced, str):  # a module-level singleton, pickled by name
        return [reduced]
    parts = list(reduced) + [None] * (5 - len(reduced))
    constructor, arguments, state, list_items, dict_items = parts[:5]
    if isinstance(state, dict):
        state = dict(sorted(state.items()))
    elif isinstance(state, tuple) and len(state) == 2 and all(s is None or isinstance(s, dict) for s in state):
        state = tuple(None if s is None else dict(sorted(s.items())) for s in state)  # (dict, slots)
    return [constructor, arguments, state, None if list_items is None else list(list_items),
            None if dict_items is None else list(dict_items)]


def _global_name(value: Any) -> str:
    """``module.qualname`` of a function, class or method; a ufunc by its numpy name."""
    if isinstance(value, np.ufunc):
        return f"numpy.{value.__name__}"
    module = getattr(value, "__module__", None) or "builtins"
    name = getattr(value, "__qualname__", None) or getattr(value, "__name__", None)
    if not name or "<" in name:
        raise TypeError(f"a job's argument {value!r} has no module-level name (a lambda or a local function): "
                        "it cannot be named in a key, nor pickled to a worker")
    return f"{module}.{name}"


def input_digest(path: str | os.PathLike[str]) -> str:
    """A sha256 hex digest of what a job reads at ``path``: a file's bytes, or every file under a
    folder (names and bytes, in sorted order; not under :data:`SKIPPED_INPUT_FOLDERS`); a path that
    does not exist has a digest of its own (the job will fail, and must not reuse anything)."""
    root = Path(path)
    h = hashlib.sha256()
    if root.is_file():
        files = [(root.name, root)]
    elif root.is_dir():
        files = sorted((p.relative_to(root).as_posix(), p) for p in root.rglob("*")
                       if p.is_file() and not SKIPPED_INPUT_FOLDERS & set(p.relative_to(root).parts[:-1]))
    else:
        _emit(h, "missing")
        return h.hexdigest()
    for name, file in files:
        _emit(h, "file", name.encode())
        _emit(h, "bytes", hashlib.sha256(file.read_bytes()).digest())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """A sha256 hex digest of the package's Python source (every ``smc_gym/**/*.py``)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for file in sorted(root.rglob("*.py")):
        _emit(h, "file", file.relative_to(root).as_posix().encode())
        _emit(h, "bytes", file.read_bytes())
    return h.hexdigest()


def package_context(version: str | None = None) -> dict[str, str]:
    """What besides a job's arguments decides its result: this package (``version``, default
    ``smc_gym.__version__``, and :func:`code_digest`) and the versions of Python and the numerical
    libraries (read from their metadata: nothing is imported)."""
    from . import __version__

    context = {"smc_gym": __version__ if version is None else version, "code": code_digest(),
               "python": ".".join(map(str, sys.version_info[:3]))}
    for name in ("numpy", "numba", "torch"):
        try:
            context[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            context[name] = ""
    return context


# --- results as data ------------------------------------------------------------------------------


def encode(value: Any, arrays: list[np.ndarray]) -> Any:
    """``value`` as JSON-able data, its numpy arrays and scalars appended to ``arrays`` (referred to
    by index). Types are kept: a tuple stays a tuple, a numpy float64 a numpy float64.

    Raises:
        TypeError: a value of a type the store does not write (the message names it).
    """
    kind = type(value)
    if value is None or kind in (bool, int, str):
        return value
    if kind is float:
        return value if math.isfinite(value) else {"float": repr(value)}
    if kind is np.ndarray or isinstance(value, np.generic):
        if value.dtype.hasobject:
            raise TypeError(f"a job's result holds an object array, which the job store does not write: {value!r:.80}")
        arrays.append(np.asarray(value))
        return {"array" if kind is np.ndarray else "scalar": len(arrays) - 1}
    if kind is list:
        return [encode(v, arrays) for v in value]
    if kind is tuple:
        return {"tuple": [encode(v, arrays) for v in value]}
    if kind is dict:
        return {"dict": [[encode(k, arrays), encode(v, arrays)] for k, v in value.items()]}
    name = f"{kind.__module__}.{kind.__qualname__}"
    if RECORD_TYPES.get(name) is kind:
        return {"record": name, "attributes": {k: encode(v, arrays) for k, v in vars(value).items()}}
    raise TypeError(f"a job's result holds a {name}, which the job store does not write (it writes None, bool, int, "
                    f"float, str, list, tuple, dict, numpy arrays and scalars, and {', '.join(RECORD_TYPES)})")


def decode(data: Any, arrays: Sequence[np.ndarray]) -> Any:
    """The value :func:`encode` described."""
    if isinstance(data, list):
        return [decode(v, arrays) for v in data]
    if not isinstance(data, dict):
        return data
    tag, payload = next(iter(data.items()))
    if tag == "float":
        return float(payload)
    if tag == "array":
        return arrays[payload]
    if tag == "scalar":
        return arrays[payload][()]
    if tag == "tuple":
        return tuple(decode(v, arrays) for v in payload)
    if tag == "dict":
        return {decode(k, arrays): decode(v, arrays) for k, v in payload}
    if tag == "record" and payload in RECORD_TYPES:
        cls = RECORD_TYPES[payload]
        record = cls.__new__(cls)
        record.__dict__.update({k: decode(v, arrays) for k, v in data["attributes"].items()})
        return record
    raise ValueError(f"not a kept result: unknown entry {tag!r}")


def write_npz(file: Any, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` as a compressed ``.npz`` (what ``np.load`` reads) into the open binary ``file``,
    with a fixed date in the zip: the same arrays give the same bytes (``np.savez`` stamps the time)."""
    with zipfile.ZipFile(file, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)


def _text_array(data: Any) -> np.ndarray:
    return np.frombuffer(json.dumps(data, separators=(",", ":")).encode(), dtype=np.uint8)


def _read_text(array: np.ndarray) -> Any:
    return json.loads(array.tobytes().decode())


# --- the store ------------------------------------------------------------------------------------


class JobStore:
    """The kept results of a run's jobs: ``<folder>/<key>.npz``, one per finished job.

    Args:
        folder: where the results are kept (created at the first one), e.g. ``<out>/.jobs/evaluate``.
        version: the package version in the keys (default ``smc_gym.__version__``).
        reuse: give back what is kept (:meth:`load`); ``False`` for a run that starts afresh: it
            keeps its own results, replacing those under the same keys, and reuses none.
    """

    def __init__(self, folder: str | os.PathLike[str], version: str | None = None, reuse: bool = True) -> None:
        if not isinstance(folder, (str, os.PathLike)):
            raise TypeError(f"folder must be a path, got {type(folder).__name__}")
        if version is not None and (not isinstance(version, str) or not version):
            raise ValueError(f"version must be a non-empty str or None, got {version!r}")
        if not isinstance(reuse, bool):
            raise TypeError(f"reuse must be a bool, got {type(reuse).__name__}")
        self.folder = Path(folder)
        self.reuse = reuse
        self.context = package_context(version)
        self._inputs: dict[str, str] = {}  # path -> input_digest, once per run (the files do not change under it)

    def key(self, job: Any) -> str:
        """The job's key: a sha256 hex digest of its function, arguments, inputs' content and the
        package (:attr:`context`); its label, cost and CPUs, which decide nothing of the result, are not in it."""
        inputs = []
        for path in job.inputs:
            name = os.path.abspath(path)
            if name not in self._inputs:
                self._inputs[name] = input_digest(name)
            inputs.append(self._inputs[name])
        return canonical_digest(("smc-gym job", STORE_FORMAT, sorted(self.context.items()), job.fn,
                                 job.args, dict(job.kwargs), inputs))

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def keys(self) -> set[str]:
        """The keys of the results kept."""
        if not self.folder.is_dir():
            return set()
        return {p.stem for p in self.folder.iterdir() if p.suffix == ".npz" and _KEY.match(p.stem)}

    def kept(self, jobs: Sequence[Any]) -> list[int]:
        """The indices of the ``jobs`` whose results are kept."""
        have = self.keys()
        return [k for k, job in enumerate(jobs) if self.key(job) in have]

    def load(self, key: str) -> tuple[bool, Any]:
        """``(True, result)`` of the job ``key``, or ``(False, None)`` if none is kept, its file is
        unreadable (then the job runs again) or the store does not :attr:`reuse`."""
        path = self.path(key)
        if not self.reuse or not path.is_file():
            return False, None
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = _read_text(data["meta"])
                if meta.get("key") != key or meta.get("format") != STORE_FORMAT:
                    return False, None
                arrays = [data[f"a{k}"] for k in range(meta["arrays"])]
                return True, decode(_read_text(data["result"]), arrays)
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, UnicodeDecodeError):
            return False, None

    def save(self, key: str, job: Any, result: Any) -> Path:
        """Keep ``result`` of ``job`` under ``key``, atomically.

        Raises:
            TypeError: the result holds a type the store does not write (:func:`encode`); names the job.
        """
        arrays: list[np.ndarray] = []
        try:
            data = encode(result, arrays)
        except TypeError as exc:
            raise TypeError(f"job [{job.label}]: {exc}") from None
        meta = {"format": STORE_FORMAT, "key": key, "label": job.label, "function": _global_name(job.fn),
                "context": self.context, "arrays": len(arrays)}
        entries = {"meta": _text_array(meta), "result": _text_array(data),
                   **{f"a{k}": a for k, a in enumerate(arrays)}}
        buffer = io.BytesIO()
        write_npz(buffer, entries)
        return atomic_write(self.path(key), lambda f: f.write(buffer.getvalue()), binary=True)

    def clear(self, keep: Iterable[str] = ()) -> int:
        """Remove every kept result but those of ``keep`` (and any temporary file a killed write left);
        the folder too once empty. Returns how many results were removed."""
        if not self.folder.is_dir():
            return 0
        keep = set(keep)
        removed = 0
        for p in self.folder.iterdir():
            if p.suffix == ".npz" and _KEY.match(p.stem) and p.stem not in keep:
                p.unlink()
                removed += 1
            elif p.name.startswith(".") and p.name.endswith(".tmp.npz"):
                p.unlink()
        if not any(self.folder.iterdir()):
            self.folder.rmdir()
        return removed


__all__ = ["RECORD_TYPES", "STORE_FORMAT", "JobStore", "canonical_digest", "code_digest", "decode", "encode",
           "input_digest", "package_context", "write_npz"]
