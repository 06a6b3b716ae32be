"""Startup checks of a dataset entry against the files already fetched (medirl.data.preflight)."""

from __future__ import annotations

import hashlib

import pytest

from medirl.data import DataFetchError, DatasetConfig, fetch_dataset
from medirl.data.preflight import entry_problems, verified_checksums

TRACKS = "t,id,x,y\n" + "".join(f"{0.4 * k:.1f},{p},{p + 0.5 * k},{p}\n" for p in range(3) for k in range(25))
OTHER = "t,id,x,y\n0.0,7,0,0\n0.4,7,0.5,0\n"
CONTENT = {"s1.csv": TRACKS.encode(), "s2.csv": OTHER.encode()}


def entry(content=CONTENT, columns=None, sha=None) -> DatasetConfig:
    return DatasetConfig.from_dict({
        "root": "ds",
        "files": [{"path": p, "url": f"https://example.invalid/{p}",
                   "sha256": (sha or {}).get(p, hashlib.sha256(b).hexdigest())} for p, b in content.items()],
        "scenes": ["s1", "s2"], "parts": {"all": "{scene}.csv"},
        "format": {"columns": columns or {"time": "t", "id": "id", "x": "x", "y": "y"}, "native_dt": 0.4},
        "splits": {"r": {"kind": "random", "seed": 0}}}, "datasets.ds")


def fetched(tmp_path, content=CONTENT):
    """A data dir and a mirror, both with ``content`` under ``ds/``."""
    for folder in ("data", "mirror"):
        for p, b in content.items():
            (tmp_path / folder / "ds" / p).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / folder / "ds" / p).write_bytes(b)
    return tmp_path / "data", tmp_path / "mirror"


def test_a_good_entry_or_one_whose_files_are_not_fetched_yet_has_no_problem(tmp_path):
    data, mirror = fetched(tmp_path)
    assert entry_problems(entry(), ["r"], data, mirror, {}) == []
    assert entry_problems(entry(columns={"time": "t", "id": "id", "x": 7, "y": "y"}), ["r"], tmp_path / "none",
                          None, {}) == []


@pytest.mark.parametrize("columns, message", [
    ({"time": "t", "id": "id", "x": "xx", "y": "y"}, "column 'xx' (format.columns.x) not found in header"),
    ({"time": "t", "id": "id", "x": 7, "y": "y"}, "column index 7 (format.columns.x) is out of range"),
    ({"time": "id", "id": "t", "x": "x", "y": "y"}, None),  # parses: the job's own checks judge the data
])
def test_a_column_the_fetched_files_do_not_have_is_a_startup_problem_naming_file_and_key(tmp_path, columns, message):
    data, mirror = fetched(tmp_path)
    problems = entry_problems(entry(columns=columns), ["r"], data, mirror, {})
    if message is None:
        assert problems == []
    else:
        # One message for the entry: the first file that does not fit its format.
        assert len(problems) == 1 and message in problems[0], problems
        assert problems[0].startswith(f"datasets.ds.format: {data / 'ds' / 's1.csv'}: ")


def test_a_wrong_sha256_is_a_startup_problem_when_two_copies_or_the_verified_record_agree(tmp_path):
    data, mirror = fetched(tmp_path)
    good = hashlib.sha256(CONTENT["s2.csv"]).hexdigest()
    wrong = entry(sha={"s2.csv": "0" * 64})
    problems = entry_problems(wrong, ["r"], data, mirror, {})
    assert problems == [f"datasets.ds: the sha256 of ds/s2.csv is {'0' * 64}, but the file under {data} and the "
                        f"mirror's copy {mirror / 'ds' / 's2.csv'} agree on {good}: fix the sha256 in the dataset entry"]
    # No mirror: the file is still the one verified before, so the entry changed.
    problems = entry_problems(wrong, ["r"], data, None, {"ds/s2.csv": good})
    assert len(problems) == 1 and f"is still the file verified with {good}: fix the sha256" in problems[0]
    # A changed data file the mirror restores, or one nothing tells about: left to fetch_data.
    (data / "ds" / "s2.csv").write_bytes(b"edited\n")
    assert entry_problems(entry(), ["r"], data, mirror, {}) == []
    assert entry_problems(entry(), ["r"], data, None, {"ds/s2.csv": good}) == []


def test_verified_checksums_reads_the_fetch_rule_s_file(tmp_path):
    path = tmp_path / "ds.sha256"
    path.write_text(f"{'a' * 64}  ds/s1.csv\n{'b' * 64}  ds/s2.csv\n")
    assert verified_checksums(path) == {"ds/s1.csv": "a" * 64, "ds/s2.csv": "b" * 64}
    assert verified_checksums(tmp_path / "none.sha256") == {}


def test_a_fetch_whose_source_agrees_with_the_present_file_blames_the_config_not_the_mirror(tmp_path):
    data, mirror = fetched(tmp_path)
    with pytest.raises(DataFetchError, match=r"checksum mismatch for s2.csv: the dataset config gives sha256 0{64}, "
                                             r"but .* agree on .*: the sha256 in the dataset config is wrong") as err:
        fetch_dataset(entry(sha={"s2.csv": "0" * 64}), data, mirror=mirror, log=lambda m: None)
    assert "point the mirror" not in str(err.value)
