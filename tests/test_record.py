"""The run record, model.json (medirl.record): one typed object, read back as written, refused when incomplete."""

import dataclasses
import json
import subprocess
import sys

import pytest

from conftest import REPO
from factories import run_key, run_record
from medirl.layout import MODEL_JSON
from medirl.record import RunRecord, read_record


def test_a_record_round_trips(tmp_path):
    record = run_record(run_key(seed=3, method="extended"), forecast_seconds=None, n_test=None)
    path = tmp_path / MODEL_JSON
    path.write_text(record.to_json())
    back = read_record(path)
    assert back == record and back.run.seed == 3 and back.epoch_seconds == (0.4, 0.5)
    assert back.forecast_seconds is None  # a model trained alone (not scored) is a record too
    on_disk = json.loads(path.read_text())
    assert set(on_disk) == {f.name for f in dataclasses.fields(RunRecord)}
    assert on_disk["run"] == {"dataset": "synthetic", "split": "split", "subset": "subset", "method": "extended",
                              "seed": 3}


@pytest.mark.parametrize("field", ["run", "forecast_seconds", "state_dict_sha256"])
def test_a_record_missing_a_field_is_refused_naming_the_file_and_the_command_that_reruns_it(tmp_path, field):
    path = tmp_path / "results/train/synthetic/split/subset/extended/seed3" / MODEL_JSON
    path.parent.mkdir(parents=True)
    old = json.loads(run_record().to_json())
    del old[field]
    path.write_text(json.dumps(old))
    job = "results/train/synthetic/split/subset/extended results/eval/synthetic/split/subset/extended"
    with pytest.raises(ValueError, match=rf"{path}: not a run record of this version of medirl \(no {field}\).*"
                                         rf"rm -rf {job} && snakemake --cores 1 {job}"):
        read_record(path)


def test_a_record_with_a_bad_or_unknown_field_is_refused_naming_it(tmp_path):
    path = tmp_path / MODEL_JSON
    good = json.loads(run_record().to_json())
    path.write_text(json.dumps({**good, "n_train": "many"}))
    with pytest.raises(ValueError, match=rf"{path}: record\.n_train: expected an integer"):
        read_record(path)
    path.write_text(json.dumps({**good, "run": {**good["run"], "seed": 1.5}}))
    with pytest.raises(ValueError, match=rf"{path}: record\.run\.seed: expected an integer"):
        read_record(path)
    path.write_text(json.dumps({**good, "variant_name": "original"}))  # a key of the records before this one
    with pytest.raises(ValueError, match=rf"{path}: record\.variant_name: unknown key"):
        read_record(path)
    # A setting this version no longer has, in a run's own record: refused with the command that reruns it.
    run_json = tmp_path / "results/train/synthetic/split/subset/extended/seed3" / MODEL_JSON
    run_json.parent.mkdir(parents=True)
    retired = {**good, "variant": {**good["variant"], "model": {**good["variant"]["model"], "dropout": 0.0}}}
    run_json.write_text(json.dumps(retired))
    job = "results/train/synthetic/split/subset/extended results/eval/synthetic/split/subset/extended"
    with pytest.raises(ValueError, match=rf"record\.variant\.model\.dropout: unknown key.*"
                                         rf"rm -rf {job} && snakemake --cores 1 {job}"):
        read_record(run_json)
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match=rf"{path}: a run record is a JSON object, got list"):
        read_record(path)


def test_reading_a_record_needs_no_torch():
    # The report and the job-time summary read records; neither imports torch.
    code = "import sys; import medirl.record, medirl.report, medirl.jobtimes; assert 'torch' not in sys.modules"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 0, done.stderr
