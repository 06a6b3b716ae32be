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
def test_a_damaged_window_file_is_named_with_the_command_that_rebuilds_it(tmp_path, damage):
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
    with pytest.raises(CorruptFileError, match=rf"{path}: cannot read the windows .*"
                                               rf"rm -rf {path} && snakemake --cores 1 {path}"):
        SplitData.load(path)
    problem = npz_problem(path)  # the startup check reads every array through: a flipped byte fails its CRC
    assert problem is not None and ("npz" in problem or "is damaged" in problem), problem


def test_a_window_file_of_another_split_or_cell_is_refused_by_its_readers(tmp_path):
    from factories import random_walkers
    from medirl.data.windows import SplitData, file_identity, window_file_problem
    from medirl.fileio import CorruptFileError
    from medirl.layout import Cell, SplitKey

    w = random_walkers(6, seed=0)
    hotel, zara1 = SplitKey("eth_ucy", "hotel"), SplitKey("eth_ucy", "zara1")
    path = tmp_path / "zara1.npz"
    SplitData(train=w, val=w, test=w).save(path, identity=file_identity(hotel))  # hotel's file copied over zara1's
    assert window_file_problem(path, file_identity(hotel)) is None
    assert len(SplitData.load(path, identity=file_identity(hotel)).test) == 6
    for key in (zara1, Cell("eth_ucy", "hotel", "tiny", 0)):
        problem = window_file_problem(path, file_identity(key))
        assert problem == f"holds the windows of split eth_ucy/hotel, format 1, not the {file_identity(key)} " \
                          "(copied or moved from another file?)"
        with pytest.raises(CorruptFileError, match=rf"{path}: holds the windows of split eth_ucy/hotel.*rm -rf {path}"):
            SplitData.load(path, identity=file_identity(key))
    SplitData(train=w, val=w, test=w).save(path)  # no identity: not a file of the workflow's present format
    assert "a window file without its identity" in window_file_problem(path, file_identity(zara1))
    with pytest.raises(CorruptFileError, match="a window file without its identity"):
        SplitData.load(path, identity=file_identity(zara1))


def test_a_missing_window_file_is_not_called_damaged(tmp_path):
    from medirl.data.windows import Windows

    with pytest.raises(FileNotFoundError, match="no such window file"):
        Windows.load(tmp_path / "nothing.npz")
