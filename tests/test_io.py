"""Atomic writes: a writer that fails midway leaves the final name absent or
unchanged, and no temporary file behind."""

import os

import pytest

from smc_gym.io import atomic_write, atomic_write_text


class Boom(RuntimeError):
    pass


def half_then_raise(f):
    f.write("policy,task\nsmc,")
    f.flush()
    raise Boom("interrupted")


def test_interrupted_write_leaves_no_file(tmp_path):
    target = tmp_path / "sub" / "summary.csv"
    with pytest.raises(Boom):
        atomic_write(target, half_then_raise)
    assert not target.exists()
    assert os.listdir(target.parent) == []


def test_interrupted_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "summary.csv"
    target.write_text("old complete content\n")
    with pytest.raises(Boom):
        atomic_write(target, half_then_raise)
    assert target.read_text() == "old complete content\n"
    assert sorted(os.listdir(tmp_path)) == ["summary.csv"]


def test_complete_write_replaces(tmp_path):
    target = tmp_path / "a.md"
    target.write_text("old")
    atomic_write_text(target, "new\n")
    assert target.read_text() == "new\n"
    atomic_write(tmp_path / "b.bin", lambda f: f.write(b"\x00\x01"), binary=True)
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert sorted(os.listdir(tmp_path)) == ["a.md", "b.bin"]


def test_prepare_output_dir_creates_checks_and_names_the_argument(tmp_path):
    from smc_gym.io import prepare_output_dir

    made = prepare_output_dir(tmp_path / "a" / "b", "--out")
    assert made.is_dir() and os.listdir(made) == []  # the probe file is gone
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match=r"^--out .*file is a file, not a folder$"):
        prepare_output_dir(tmp_path / "file", "--out")
    with pytest.raises(ValueError, match=r"^--dest /proc/nope cannot be written to: "):
        prepare_output_dir("/proc/nope", "--dest")
    with pytest.raises(ValueError, match=r"cannot be written to"):
        prepare_output_dir(tmp_path / "file" / "below", "--out")  # a parent that is a file
