"""Fetching: mirror copy with verification, download (urllib monkeypatched: tests never touch the network)."""

from __future__ import annotations

import copy
import hashlib
import io
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from conftest import load_config
from medirl.data import DataFetchError, DatasetConfig, fetch_dataset, resolve_mirror
from medirl.data.fetch import MIRROR_ENV

CONTENT = {"a/one.csv": b"t,id,x,y\n0,1,0,0\n", "two.csv": b"t,id,x,y\n0,2,1,1\n"}


def entry(content=CONTENT, root="ds") -> DatasetConfig:
    return DatasetConfig.from_dict({
        "root": root,
        "files": [{"path": p, "url": f"https://example.invalid/{p}", "sha256": hashlib.sha256(b).hexdigest()}
                  for p, b in content.items()],
        "scenes": ["two"], "parts": {"all": "{scene}.csv"},
        "format": {"columns": {"time": "t", "id": "id", "x": "x", "y": "y"}, "native_dt": 0.4},
        "splits": {"s": {"kind": "random", "seed": 0}}}, "datasets.ds")


@pytest.mark.parametrize("path", ["../somewhere", "/abs/data", "ok/../../up", "~/data", "C:\\data", "a\\..\\.."])
def test_a_dataset_root_or_file_path_cannot_leave_the_data_dir_or_the_mirror(path):
    entry(root="ds/inner")  # a nested relative root is fine
    with pytest.raises(ValueError, match=r"datasets.ds.root: must be a relative path inside the data dir"):
        entry(root=path)
    with pytest.raises(ValueError, match=r"datasets.ds.files\[0\].path: must be a relative path inside the dataset root"):
        entry(content={path: b"", "two.csv": CONTENT["two.csv"]})


@pytest.mark.parametrize("root", ["../scenes", "/tmp/scenes"])
def test_a_scene_context_root_cannot_leave_the_data_dir_or_the_mirror(root):
    dataset = copy.deepcopy(load_config()["datasets"]["eth_ucy"])
    DatasetConfig.from_dict(dataset, "datasets.eth_ucy")  # the shipped entry is valid
    dataset["scene_context"]["root"] = root
    with pytest.raises(ValueError, match=r"datasets.eth_ucy.scene_context.root: must be a relative path inside"):
        DatasetConfig.from_dict(dataset, "datasets.eth_ucy")


def make_mirror(tmp: Path, content=CONTENT) -> Path:
    for p, b in content.items():
        (tmp / "mirror" / "ds" / p).parent.mkdir(parents=True, exist_ok=True)
        (tmp / "mirror" / "ds" / p).write_bytes(b)
    return tmp / "mirror"


@pytest.fixture(autouse=True)
def no_network(monkeypatch):
    def refuse(url, *a, **k):
        raise urllib.error.URLError("network disabled in tests")
    monkeypatch.setattr(urllib.request, "urlopen", refuse)


def test_fetch_from_mirror_verifies_and_skips_present(tmp_path):
    mirror = make_mirror(tmp_path)
    logs = []
    sums = fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=logs.append)
    for p, b in CONTENT.items():
        assert (tmp_path / "data" / "ds" / p).read_bytes() == b
        assert sums[f"ds/{p}"] == hashlib.sha256(b).hexdigest()  # keyed by the path in the data dir
    assert "fetched and verified 2 file(s)" in logs[-1]
    # already present and verified: nothing is copied (the mirror may even be gone)
    for p in CONTENT:
        (mirror / "ds" / p).unlink()
    logs.clear()
    fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=logs.append)
    assert logs == []


def test_checksum_mismatch_is_an_error_and_leaves_nothing(tmp_path):
    mirror = make_mirror(tmp_path, {**CONTENT, "two.csv": b"tampered\n"})
    with pytest.raises(DataFetchError, match=r"checksum mismatch for two.csv .*MEDIRL_DATA_MIRROR"):
        fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=lambda m: None)
    ds = tmp_path / "data" / "ds"
    # only the verified first file: no two.csv, and no temporary file left beside it
    assert sorted(p.relative_to(ds).as_posix() for p in ds.rglob("*")) == ["a", "a/one.csv"]


def test_corrupted_local_file_is_fetched_again(tmp_path):
    mirror = make_mirror(tmp_path)
    fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=lambda m: None)
    (tmp_path / "data" / "ds" / "two.csv").write_bytes(b"broken")
    logs = []
    fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=logs.append)
    assert (tmp_path / "data" / "ds" / "two.csv").read_bytes() == CONTENT["two.csv"]
    assert any("checksum differs" in m for m in logs)


def test_no_mirror_no_network_says_what_to_do(tmp_path):
    with pytest.raises(DataFetchError, match=rf"could not download ds/.* without network access, set .*{MIRROR_ENV}"):
        fetch_dataset(entry(), tmp_path / "data", mirror=None, log=lambda m: None)


def test_missing_file_in_mirror(tmp_path):
    mirror = make_mirror(tmp_path, {"two.csv": CONTENT["two.csv"]})
    with pytest.raises(DataFetchError, match=r"one.csv not found in the data mirror"):
        fetch_dataset(entry(), tmp_path / "data", mirror=mirror, log=lambda m: None)


def test_download_verifies(tmp_path, monkeypatch):
    served = {f"https://example.invalid/{p}": b for p, b in CONTENT.items()}
    monkeypatch.setattr(urllib.request, "urlopen", lambda url, timeout=None: io.BytesIO(served[url]))
    fetch_dataset(entry(), tmp_path / "data", log=lambda m: None)
    assert (tmp_path / "data" / "ds" / "a" / "one.csv").read_bytes() == CONTENT["a/one.csv"]
    served["https://example.invalid/two.csv"] = b"changed upstream"
    (tmp_path / "data" / "ds" / "two.csv").unlink()
    with pytest.raises(DataFetchError, match="checksum mismatch for two.csv from https://example.invalid/two.csv"):
        fetch_dataset(entry(), tmp_path / "data", log=lambda m: None)


def test_resolve_mirror(tmp_path, monkeypatch):
    monkeypatch.delenv(MIRROR_ENV, raising=False)
    assert resolve_mirror(None) is None
    monkeypatch.setenv(MIRROR_ENV, str(tmp_path))
    assert resolve_mirror(None) == tmp_path.resolve()
    other = tmp_path / "other"
    other.mkdir()
    assert resolve_mirror(str(other)) == other.resolve()  # the config value wins over the environment
    with pytest.raises(DataFetchError, match="from config key data_mirror"):
        resolve_mirror(str(tmp_path / "nowhere"))
    monkeypatch.setenv(MIRROR_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(DataFetchError, match=f"from environment variable {MIRROR_ENV}"):
        resolve_mirror("")
