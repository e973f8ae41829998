"""Atomic file output: a result file is either complete or absent (or the old one).

Each writer writes to a temporary file in the destination's folder, flushes
and fsyncs it, then ``os.replace``-s it onto the final name (atomic on POSIX
and Windows within one filesystem). If the writer raises, the temporary file
is removed and the final name is untouched.
"""

from __future__ import annotations

import csv
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[Any]], None], binary: bool = False) -> Path:
    """Write a file atomically.

    Args:
        path: the final file name; its folder is created if missing.
        write: called with the open temporary file; writes the content.
        binary: open the temporary file in binary mode (else text, UTF-8, ``\\n`` newlines).

    Returns:
        The final path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The suffix keeps the extension so that format-sniffing writers still work.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    try:
        # mkstemp creates 0600; give the file the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if binary:
            f: IO[Any] = os.fdopen(fd, "wb")
        else:
            f = os.fdopen(fd, "w", encoding="utf-8", newline="\n")
        with f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    return atomic_write(path, lambda f: f.write(text))


def write_csv(path: str | os.PathLike[str], columns: Sequence[str], rows: Iterable[Mapping[str, Any]],
              cell: Callable[[Any], Any]) -> Path:
    """Write ``rows`` as a CSV file atomically: a header of ``columns``, then each row's values of
    those columns as ``cell`` spells them (the csv module writes the rest with ``str``, ``None`` as
    an empty field)."""
    def write(f: IO[Any]) -> None:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for row in rows:
            w.writerow([cell(row[c]) for c in columns])

    return atomic_write(path, write)


def significant(digits: int) -> Callable[[Any], Any]:
    """A ``cell`` for :func:`write_csv`: floats with ``digits`` significant digits, the rest as they are."""
    return lambda value: f"{value:.{digits}g}" if isinstance(value, float) else value


def prepare_output_dir(path: str | os.PathLike[str], argument: str = "--out") -> Path:
    """Create the folder ``path`` (and its parents) if missing and check that a
    file can be written in it, so that a script fails at its start, not after
    its work.

    Args:
        path: the output folder.
        argument: the name of the argument (or flag) that gave it, for the message.

    Raises:
        ValueError: one line naming ``argument``, the path and why it cannot be used
            (it is a file, it cannot be created, or it is not writable).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{argument} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as error:
        raise ValueError(f"{argument} {path} cannot be written to: {error.strerror or error}") from None
    return path


__all__ = ["atomic_write", "atomic_write_text", "prepare_output_dir"]
