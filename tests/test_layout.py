"""The file layout (medirl.layout): a run's train files and the data paths, formatted once and parsed back."""

import pytest

from medirl.layout import LOSSES_CSV, MODEL_JSON, MODEL_PT, DatasetKey, RunKey, SplitKey

RUN = RunKey("eth_ucy", "zara1", "tiny", "original", 2)


@pytest.mark.parametrize("method, name", [(RunKey.model_json, MODEL_JSON), (RunKey.model_pt, MODEL_PT),
                                          (RunKey.losses_csv, LOSSES_CSV)])
def test_a_runs_train_files_are_in_its_folder_and_parse_back(method, name):
    path = method(RUN)
    assert path == f"results/train/eth_ucy/zara1/tiny/original/seed2/{name}"
    assert RunKey.from_train_file(path, name) == RUN
    assert RunKey.from_train_file("/elsewhere/" + path, name) == RUN  # root-agnostic
    other = next(n for n in (MODEL_JSON, MODEL_PT, LOSSES_CSV) if n != name)
    with pytest.raises(ValueError, match=f"not a .*/{other}' path"):
        RunKey.from_train_file(path, other)


def test_the_three_train_files_have_three_names():
    assert len({RUN.model_json(), RUN.model_pt(), RUN.losses_csv()}) == 3


def test_data_paths_and_their_patterns():
    assert DatasetKey("eth_ucy").checksums() == "resources/checksums/eth_ucy.sha256"
    assert DatasetKey.wildcards().checksums() == "resources/checksums/{dataset}.sha256"
    assert DatasetKey.wildcards().log("fetch_data") == "logs/fetch_data/{dataset}.log"
    assert SplitKey("eth_ucy", "zara1").windows_npz() == "resources/windows/eth_ucy/zara1.npz"
    assert SplitKey("eth_ucy", "zara1").windows_npz("/tmp/cache") == "/tmp/cache/eth_ucy/zara1.npz"
    assert SplitKey.wildcards().windows_npz() == "resources/windows/{dataset}/{split}.npz"
    assert SplitKey.wildcards().benchmark("prepare_windows") == "benchmarks/prepare_windows/{dataset}/{split}.tsv"

