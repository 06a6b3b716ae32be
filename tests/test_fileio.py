"""Atomic writes: complete file or old file, never a torn one or a stray temporary."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from medirl.fileio import atomic_write


def test_writes_new_file_and_creates_folders(tmp_path):
    target = tmp_path / "a" / "b" / "out.txt"
    assert atomic_write(target, lambda tmp: tmp.write_text("hello")) == target
    assert target.read_text() == "hello"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.txt"]


def test_failure_keeps_old_file_and_removes_temporary(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")

    def half_write(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(target, half_write)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_failure_without_old_file_leaves_nothing(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, lambda tmp: (_ for _ in ()).throw(KeyboardInterrupt()))
    assert list(tmp_path.iterdir()) == []


def test_temporary_is_hidden_beside_target_with_its_suffix(tmp_path):
    seen = []
    atomic_write(tmp_path / "w.npz", lambda tmp: seen.append(tmp) or np.savez(tmp, a=np.arange(3)))
    (tmp,) = seen
    assert tmp.parent == tmp_path and tmp.name.startswith(".w.npz.") and tmp.suffix == ".npz"
    # np.savez kept the name (it appends .npz to any other suffix), so the rename moved the data.
    with np.load(tmp_path / "w.npz") as z:
        assert z["a"].tolist() == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.npz"]


def test_permissions_follow_umask_not_mkstemp(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write(tmp_path / "out.txt", lambda tmp: tmp.write_text("x"))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out.txt").stat().st_mode) == 0o644


# ------------------------------------------------------- damaged window files


def _saved_split(tmp_path):
    from factories import random_walkers
    from medirl.data.windows import SplitData

    w = random_walkers(6, seed=0)
    path = tmp_path / "seed0.npz"
    SplitData(train=w, val=w, test=w).save(path)
    return path


@pytest.mark.parametrize("damage", ["truncate", "flip", "empty"])
def test_a_damaged_window_file_is_named_with_how_to_rebuild_it(tmp_path, damage):
    from medirl.data.windows import SplitData
    from medirl.fileio import CorruptFileError, npz_problem

    path = _saved_split(tmp_path)
    good = SplitData.load(path)
    assert npz_problem(path) is None and len(good.test) == 6
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flip":  # one byte inside the first member's compressed data: only its CRC tells
        i = 200
        path.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
    else:
        path.write_bytes(b"")
    with pytest.raises(CorruptFileError, match=rf"{path}: cannot read the windows .*delete it and run snakemake again"):
        SplitData.load(path)
    if damage != "flip":  # the startup check reads only the zip directory
        assert "npz" in npz_problem(path)


def test_a_missing_window_file_is_not_called_damaged(tmp_path):
    from medirl.data.windows import Windows

    with pytest.raises(FileNotFoundError, match="no such window file"):
        Windows.load(tmp_path / "nothing.npz")
