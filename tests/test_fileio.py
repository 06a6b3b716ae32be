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
