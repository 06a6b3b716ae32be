"""The study grid and its vocabulary (medirl.study): paths formatted and parsed, the grid, bad entries."""

from __future__ import annotations

import copy
import re
import subprocess
import sys

import pytest

import yaml

from conftest import REPO, load_config, without_the_choice
from medirl.data.subsets import SubsetConfig
from medirl.channels import channel_names
from medirl.footprint import model_job_mb, model_job_parts
from medirl.study import (ANCHOR, BASELINES, NAME_PATTERN, REFERENCE, RUN_FIELDS, Cell, ModelJob, RunKey,
                          StatsConfig, Study, variant_order)
from medirl.variant import resolve_variant

RUN = RunKey("eth_ucy", "zara1", "tiny", "no_discount", 3)


def test_run_paths_format_and_parse_back():
    assert RUN.path() == "eth_ucy/zara1/tiny/no_discount/seed3"
    assert RUN.train_dir() == "results/train/eth_ucy/zara1/tiny/no_discount/seed3"
    assert RUN.eval_csv() == "results/eval/eth_ucy/zara1/tiny/no_discount/seed3.csv"
    assert RUN.log("train") == "logs/train/eth_ucy/zara1/tiny/no_discount/seed3.log"
    assert RUN.benchmark("evaluate") == "benchmarks/evaluate/eth_ucy/zara1/tiny/no_discount/seed3.tsv"
    assert RunKey.from_eval_csv("/any/root/" + RUN.eval_csv()) == RUN
    assert RunKey.from_train_file(RUN.train_dir() + "/losses.csv", "losses.csv") == RUN
    assert RUN.as_dict() == dict(zip(RUN_FIELDS, ("eth_ucy", "zara1", "tiny", "no_discount", 3)))
    assert Cell("eth_ucy", "zara1", "tiny", 3).run("no_discount") == RUN
    assert Cell("eth_ucy", "zara1", "tiny", 3).draw_npz() == "resources/draws/eth_ucy/zara1/tiny/seed3.npz"
    assert RunKey.from_run_file("benchmarks/model/" + RUN.path() + ".tsv", ".tsv") == RUN


@pytest.mark.parametrize("path", ["a/b/c/seed1.csv", "r/d/s/sub/m/seed1.txt", "r/d/s/sub/m/seedx.csv",
                                  "r/d/s/sub/m/run1.csv"])
def test_bad_eval_paths_are_errors(path):
    with pytest.raises(ValueError, match="not an eval file path"):
        RunKey.from_eval_csv(path)


def test_bad_train_paths_are_errors():
    with pytest.raises(ValueError, match="losses.csv"):
        RunKey.from_train_file(RUN.train_dir() + "/model.json", "losses.csv")
    with pytest.raises(ValueError, match="seed"):
        RunKey.from_train_file("results/train/d/s/sub/m/run3/losses.csv")


def test_wildcard_patterns_are_the_same_layout():
    model = RunKey.wildcards(method="{variant}")
    assert model.eval_csv() == "results/eval/{dataset}/{split}/{subset}/{variant}/seed{seed}.csv"
    assert model.log("train") == "logs/train/{dataset}/{split}/{subset}/{variant}/seed{seed}.log"
    assert Cell.wildcards().run("cv").eval_csv() == "results/eval/{dataset}/{split}/{subset}/cv/seed{seed}.csv"
    assert Cell.wildcards().benchmark("baseline") == "benchmarks/baseline/{dataset}/{split}/{subset}/seed{seed}.tsv"
    # A pattern filled in is the concrete path.
    assert model.eval_csv().format(**{**RUN.as_dict(), "variant": RUN.method}) == RUN.eval_csv()


def test_model_job_paths_hold_its_runs_paths():
    job = RUN.job()
    assert job == ModelJob("eth_ucy", "zara1", "tiny", "no_discount") and job.run(3) == RUN and RUN.cell().run(RUN.method) == RUN
    # The job's output folders contain exactly its runs' files.
    assert RUN.eval_csv().startswith(job.eval_dir() + "/") and RUN.train_dir().startswith(job.train_dir() + "/")
    assert job.log("model") == "logs/model/eth_ucy/zara1/tiny/no_discount.log"
    assert ModelJob.from_benchmark("/root/" + job.benchmark("model")) == job
    assert ModelJob.wildcards().eval_dir() == "results/eval/{dataset}/{split}/{subset}/{variant}"
    for bad in ("benchmarks/model/d/s/sub/seed0.tsv", "d/s/sub/v.csv", "s/v.tsv"):
        with pytest.raises(ValueError, match="not a model job benchmark path"):
            ModelJob.from_benchmark(bad)


def test_model_jobs_cover_the_model_runs_once():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["seeds"] = [0, 1]
    study = Study.from_config(config)
    jobs = study.model_jobs()
    assert len(set(jobs)) == len(jobs)
    assert sorted(r for job in jobs for r in study.job_runs(job)) == sorted(study.model_runs())
    kept = {r for job in jobs for r in map(job.run, study.kept_seeds(job))}
    assert kept == set(study.checkpoint_runs()) and set(study.kept_runs()) < kept


def test_an_entry_that_changes_only_forecast_settings_forecasts_with_its_parents_network():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["seeds"] = [0, 1]
    # A chain of forecast-only entries, and a parent that does not run on tiny_all.
    config["ablations"]["extended_no_blend_no_clustering"] = {"extends": "extended_no_blend", "reduction": "none"}
    # (extended_king_moves: the network extended_no_blend may take its deterministic forecast from)
    config["subset_variants"]["tiny_all"] = ["original", "extended_no_blend", "extended_king_moves"]
    study = Study.from_config(config)
    tiny = ModelJob("eth_ucy", "zara1", "tiny", "extended")
    for name in ("extended_no_blend", "extended_no_clustering", "extended_no_blend_no_clustering"):
        assert study.trained_by(ModelJob("eth_ucy", "zara1", "tiny", name)) == tiny
    # An entry that changes a training setting, the parent itself and a variant without parent train.
    for name in ("extended_no_mirror", "extended", "original", "no_discount"):
        assert study.trained_by(ModelJob("eth_ucy", "zara1", "tiny", name)) is None
    # Where extended does not run, extended_no_blend trains its own network.
    assert study.trained_by(ModelJob("eth_ucy", "zara1", "tiny_all", "extended_no_blend")) is None
    # The parent's job keeps every seed's weights for them; the children keep what keep_models says.
    assert study.serves_others(tiny) and study.kept_seeds(tiny) == [0, 1]
    assert study.kept_seeds(ModelJob("eth_ucy", "zara1", "tiny", "extended_no_mirror")) == []
    assert not study.serves_others(ModelJob("eth_ucy", "zara1", "tiny_all", "extended_no_blend"))
    # No training term in its cost.
    assert study.job_cost(ModelJob("eth_ucy", "zara1", "tiny", "extended_no_blend")) < study.job_cost(tiny)


def test_an_entry_keeps_the_networks_it_may_take_its_deterministic_forecast_from():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["seeds"] = [0, 1]
    study = Study.from_config(config)
    extended, king = (ModelJob("eth_ucy", "zara1", "tiny", v) for v in ("extended", "extended_king_moves"))
    assert study.deterministic_sources(extended) == [king]
    assert study.deterministic_sources(king) == []  # the lattice part chooses nothing
    assert study.serves_others(king) and study.kept_seeds(king) == [0, 1]
    # it starts before the job that reads it would
    assert study.job_priority(king) > study.job_cost(extended) > study.job_cost(king)
    assert study.job_priority(ModelJob("eth_ucy", "zara1", "tiny", "original")) == study.job_cost(
        ModelJob("eth_ucy", "zara1", "tiny", "original"))
    # the forecast-only children choose too (from the same network), and no_choice does not
    assert study.deterministic_sources(ModelJob("eth_ucy", "zara1", "tiny", "extended_no_blend")) == [king]
    assert study.deterministic_sources(ModelJob("eth_ucy", "zara1", "tiny", "extended_no_choice")) == []
    # the parts that train a network of their own extend no_choice: their partner and they choose nothing
    for part in ("extended_no_mirror", "extended_no_scene", "extended_dense"):
        assert study.parents[part] == "extended_no_choice"
        assert study.deterministic_sources(ModelJob("eth_ucy", "zara1", "tiny", part)) == []


def test_job_cost_starts_the_benchmark_jobs_before_the_grid():
    study = Study.from_config(load_config())
    jobs = sorted(study.model_jobs(), key=study.job_cost, reverse=True)
    n_benchmark = sum(job.subset == "benchmark" for job in jobs)
    assert {job.subset for job in jobs[:n_benchmark]} == {"benchmark"}
    assert jobs[0].variant == "extended"  # the larger lattice
    assert all(study.job_cost(job) > 0 for job in jobs)


def test_quick_study_grid():
    config = load_config("config/quick.yaml")
    study = Study.from_config(config)
    assert study.splits == (("thor_magni", "scenario5"), ("eth_ucy", "zara1"))
    assert list(study.subsets) == ["tiny", "tiny_all", "tiny_val"] and study.seeds == (0,)
    assert dict(study.scored_on) == {"tiny": "test", "tiny_all": "test", "tiny_val": "val"}
    assert list(study.variants) == list(config["ablations"])
    assert study.cells() == [Cell("thor_magni", "scenario5", sub, 0) for sub in ("tiny", "tiny_all", "tiny_val")] + \
        [Cell("eth_ucy", "zara1", sub, 0) for sub in ("tiny", "tiny_all", "tiny_val")]
    # Without z, removing z is the original model itself: left out on eth_ucy only; without scene maps,
    # removing the scene channels removes nothing: left out on thor_magni only.
    assert list(study.not_applicable) == [("thor_magni", "extended_no_scene"), ("eth_ucy", "no_state_dim")]
    assert "eth_ucy (no height z recorded)" in study.not_applicable[("eth_ucy", "no_state_dim")]
    assert "thor_magni (no scene maps)" in study.not_applicable[("thor_magni", "extended_no_scene")]
    runs = study.model_runs()
    # Every variant on tiny; subset_variants gives tiny_all and tiny_val the original only.
    assert dict(study.subset_variants) == {"tiny": tuple(config["ablations"]), "tiny_all": (REFERENCE,),
                                           "tiny_val": (REFERENCE,)}
    assert len(runs) == 2 * len(config["ablations"]) - 2 + 2 + 2
    assert [r for r in runs if r.subset == "tiny_all"] == [RunKey("thor_magni", "scenario5", "tiny_all", REFERENCE, 0),
                                                           RunKey("eth_ucy", "zara1", "tiny_all", REFERENCE, 0)]
    assert RunKey("eth_ucy", "zara1", "tiny", "no_state_dim", 0) not in runs
    # keep_models: the runs whose variant, seed and subset are each listed.
    keep = config["keep_models"]
    assert study.kept_runs() == [r for r in runs if r.method in keep["variants"] and r.subset in keep["subsets"]
                                 and r.seed in keep.get("seeds", [r.seed])]
    # Every baseline once in each of the 6 cells, before the 30 model runs.
    cells = [(d, s, sub) for d, s in (("thor_magni", "scenario5"), ("eth_ucy", "zara1"))
             for sub in ("tiny", "tiny_all", "tiny_val")]
    assert study.baseline_runs() == [RunKey(*c, b, 0) for c in cells for b in BASELINES]
    assert len(runs) == 30 and study.runs()[:6 * len(BASELINES)] == study.baseline_runs()
    assert study.runs()[6 * len(BASELINES):] == runs
    assert study.run_variants == ["original", "no_hidden_layer", "no_state_dim", "no_discount", "leaky_relu", "mse_loss",
                                  "extended", *(v for v in config["ablations"] if v.startswith("extended_"))]
    # A variant's settings: the base with its own override, nothing of another ablation; an entry that
    # extends another: that entry's, its own change on top (along the chain: extended_no_mirror extends
    # extended_no_choice, which extends extended).
    assert study.settings["no_discount"] == {**config["base"], **config["ablations"]["no_discount"]}
    assert study.settings["extended_no_choice"] == {**study.settings["extended"], "deterministic_from": []}
    assert study.settings["extended_no_mirror"] == {**study.settings["extended_no_choice"], "mirror": False}
    assert set(study.parents) == {v for v in config["ablations"] if v.startswith("extended_")}
    assert set(study.parents.values()) == {"extended", "extended_no_choice"}
    assert study.method_order == variant_order(config["ablations"]) + list(BASELINES)
    assert study.references == [REFERENCE, ANCHOR]  # both run here, so both are compared against


def test_variant_order_puts_the_reference_first():
    assert variant_order(["b", REFERENCE, "a"]) == [REFERENCE, "b", "a"]
    assert variant_order(["b", "a"]) == ["b", "a"]


@pytest.mark.parametrize("edit, message", [
    (lambda c: c["splits"].update(nowhere=["x"]), "splits.nowhere: no such dataset"),
    (lambda c: c["splits"].update(eth_ucy=["zara9"]), "splits.eth_ucy: split 'zara9' is not defined"),
    (lambda c: c.update(splits={"eth_ucy": [], "thor_magni": []}), "splits: the study selects no dataset split"),
    (lambda c: c["ablations"].update({ANCHOR: {}}), f"ablations.{ANCHOR}: the name is taken by a baseline"),
    (lambda c: c["ablations"].update(typo={"gama": 1.0}), "ablations.typo.gama: unknown variant setting"),
    (lambda c: c["subset_variants"].update(nosuch=[REFERENCE]), "subset_variants.nosuch: no such subset"),
    (lambda c: c["subset_variants"].update(tiny=["extnded"]), "subset_variants.tiny: ['extnded'] are not variants"),
    (lambda c: c["subset_variants"].update(tiny=[]), "subset_variants.tiny: empty"),
    (lambda c: c["subset_seeds"].update(nosuch=[0]), "subset_seeds.nosuch: no such subset"),
    (lambda c: c["subset_seeds"].update(tiny=[]), "subset_seeds.tiny: empty"),
    (lambda c: c["keep_models"].update(seeds=[7]), "keep_models.seeds: [7] not in the study's seeds"),
    (lambda c: c["keep_models"].update(subsets=["medium"]), "keep_models.subsets: ['medium'] not in"),
    (lambda c: c["keep_models"].update(variant=[REFERENCE]), "keep_models.variant: unknown key"),
    (lambda c: c["baselines"].update(new={"kind": "kalman"}), "baselines.new.kind: allowed"),
    (lambda c: c["baselines"].update(new={"kind": "linear", "heading_sd_deg": 5}), "baselines.new.heading_sd_deg"),
    (lambda c: c["baselines"].update({ANCHOR: {"kind": "linear"}}), f"baselines.{ANCHOR}: every method is compared"),
    (lambda c: c["baselines"].pop(ANCHOR), f"baselines.{ANCHOR}: every method is compared"),
    # Cross-references a later job looks up by name: refused when the grid is built.
    (lambda c: c["report"].update(benchmark_dataset="nosuch"), "report.benchmark_dataset: 'nosuch' is not a dataset"),
    # A dataset the datasets define but the study runs no split of (quick.yaml runs both; one removed).
    (lambda c: c["report"].update(benchmark_dataset="eth_ucy") or c["splits"].pop("eth_ucy"),
     "report.benchmark_dataset: 'eth_ucy' has no split in the study"),
    (lambda c: c["report"].update(benchmark_subset="nosuch"), "report.benchmark_subset: 'nosuch' is not a subset"),
    (lambda c: c["report"].update(headline_subset="nosuch"), "report.headline_subset: 'nosuch' is not a subset"),
    # An overlay that removes the headline subset (quick.yaml's tiny) but leaves the key naming it.
    (lambda c: c["subsets"].pop("tiny") and c["keep_models"].pop("subsets"), "report.headline_subset: 'tiny' is not"),
    (lambda c: c["report"].update(scene_figure_split="zara9"), "report.scene_figure_split: 'zara9' is not a split"),
    # A split of the datasets that the study does not run draws no figure either.
    (lambda c: c["report"].update(scene_figure_split="hotel"), "report.scene_figure_split: 'hotel' is not a split"),
    (lambda c: c["report"].update(scene_figure_variant="extnded"), "report.scene_figure_variant: 'extnded' is not"),
    (lambda c: c.update(stats={"references": [ANCHOR]}), f"stats.references: must include ['{REFERENCE}']"),
    (lambda c: c.update(stats={"references": [REFERENCE, ANCHOR, "nosuch"]}),
     "stats.references: ['nosuch'] are not methods"),
    # The statistics' and subsets' settings are parsed with the grid, not first by the job that reads them.
    (lambda c: c.update(stats={"ci_level": 2}), "stats.ci_level: must lie in (0.5, 1)"),
    (lambda c: c["subsets"].update(v={"train": 4, "test": 3, "score_on": "val"}), "subsets.v.test: a subset scored"),
    (lambda c: c["ablations"].update({"a" * 300: {}}), "ablations." + "a" * 40 + "...: a name must match"),
    (lambda c: c["ablations"].update({"a" * 65: {}}), "ablations." + "a" * 40 + "...: a name must match"),
    (lambda c: c["subsets"].update({"../up": {"train": 1, "val": 1, "test": 1}}), "subsets.../up: a name must match"),
    (lambda c: c["ablations"].update(big={"cells_forward": 300, "cells_side": 150}),
     "ablations.big: a model job (subset tiny) needs at least"),
    (lambda c: c["ablations"].update(big={"cells_forward": 300, "cells_side": 150}),
     "the log-policy on the lattice (cells_forward=300, cells_back=2, cells_side=150"),
    # What a job allocates besides the lattice: wide layers, the KDE's draws.
    (lambda c: c["ablations"].update(wide={"hidden_sizes": [32768, 32768]}),
     "ablations.wide: a model job (subset tiny) needs at least"),
    (lambda c: c["ablations"].update(wide={"hidden_sizes": [32768, 32768]}),
     "the networks (dense, hidden_sizes [32768, 32768])"),
    (lambda c: c["ablations"].update(kde={"kde_samples": 2_000_000}), "max(oversample, kde_samples) = 2000000 per window"),
    (lambda c: c["ablations"].update(big={"cells_forward": 2000, "cells_side": 2000, "architecture": "cellwise"}),
     "over the 4000 MB the rule model declares"),
    # cv_sampled fits its noise on at least two training windows.
    (lambda c: c["subsets"].update(tiny={"train": 1, "val": 8, "test": 12}),
     "subsets.tiny.train: 1 training window(s), but baselines.cv_sampled (kind cv_sampled) is fitted on at least 2"),
    # The best-of-K columns are named for K = 20.
    (lambda c: c["ablations"].update(k5={"n_samples": 5, "oversample": 40}), "ablations.k5.n_samples: 5, but"),
    (lambda c: c["base"].update(n_samples=21), "ablations.original.n_samples: 21, but"),
    # An entry that extends another names an entry other than itself, reached without a loop, and changes it.
    (lambda c: c["ablations"].update(x={"extends": "nosuch"}), "ablations.x.extends: 'nosuch' is not another"),
    (lambda c: c["ablations"].update(x={"extends": "x", "gamma": 0.5}), "ablations.x.extends: 'x' is not another"),
    (lambda c: c["ablations"].update(a={"extends": "b", "gamma": 0.5}, b={"extends": "a", "mirror": False}),
     "ablations.a.extends: the chain a -> b -> a comes back to itself"),
    (lambda c: c["ablations"].update(x={"extends": "extended", "mirror": True}),
     "ablations.x: extends extended but changes none of its settings"),
    (lambda c: c["ablations"].update(x={"extends": "extended", "weight_decay": 0.0}),  # base's value: no change
     "ablations.x: extends extended but changes none of its settings"),
    (lambda c: c["base"].update(extends="extended"), "base.extends: belongs to an ablations entry"),
    # deterministic_from names other entries that train their own network in each of the entry's cells.
    (lambda c: c["ablations"]["extended"].update(deterministic_from=["nosuch"]),
     "ablations.extended.deterministic_from: 'nosuch' is not another ablations entry"),
    (lambda c: c["ablations"]["extended"].update(deterministic_from=["extended"]),
     "ablations.extended.deterministic_from: 'extended' is not another"),
    (lambda c: c["ablations"]["extended"].update(deterministic_from=["extended_no_choice"]),
     "ablations.extended.deterministic_from: extended_no_choice changes only forecast settings of extended"),
    (lambda c: c["ablations"]["no_discount"].update(deterministic_from=["extended"]),
     "ablations.no_discount.deterministic_from: extended chooses its own deterministic forecast"),
    (lambda c: c["subset_variants"].update(tiny_all=["original", "extended"]),
     "ablations.extended.deterministic_from: extended_king_moves does not run in thor_magni/scenario5, subset tiny_all"),
    (lambda c: c["ablations"].update(x={"extends": "extended", "cv_blend": 0.5})
     or c["subset_variants"].update(tiny_val=["original", "x"]),
     "ablations.x.deterministic_from: chooses the network of the deterministic forecast on the "
     "run's validation windows, but subsets.tiny_val (score_on: val)"),
])
def test_bad_entries_name_their_config_key(edit, message):
    config = copy.deepcopy(load_config("config/quick.yaml"))
    edit(config)
    with pytest.raises(ValueError, match=re.escape(message)):
        Study.from_config(config)


def test_a_64_character_name_passes_the_startup_checks():
    # The shipped configs pass them too: tests/test_workflow.py dry-runs each one, which builds the study.
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["ablations"]["b" * 64] = {}
    assert "b" * 64 in Study.from_config(config).variants


def test_the_memory_estimate_grows_with_the_lattice_and_counts_the_dense_pooling_matrix():
    config = load_config()
    # The base with 200 rollouts per window: the rollouts' memory does not grow with the lattice (at the
    # default 1000 and 2000 KDE draws it is most of the small lattice's estimate, and the ratio below
    # would measure the sampler).
    base = {**config["base"], "oversample": 200, "kde_samples": 200}
    small, large = (resolve_variant(base, {"cells_forward": f, "cells_side": s}, "t") for f, s in ((12, 6), (48, 24)))
    # 13x the states: the (rows, H, S, A) policy 13x; the (blocks, S) pooling matrix and the 2048 x S last
    # layer grow by about 90 MB; the rollouts and the 4096 x 2048 layer (128 MB with Adam's copies) stay.
    parts = {v: model_job_parts(v, 40) for v in (small, large)}
    assert parts[large]["policy"] > 10 * parts[small]["policy"]
    assert parts[large]["networks"] - parts[small]["networks"] > 80 and parts[small]["networks"] > 128
    assert parts[large]["rollouts"] == parts[small]["rollouts"]
    # A narrow cellwise network: no pooling matrix, and its per-state activations stay small.
    cellwise = resolve_variant(base, {"architecture": "cellwise", "hidden_sizes": [64], "cells_forward": 48,
                                      "cells_side": 24}, "t")
    assert model_job_mb(cellwise, 40) < model_job_mb(large, 40)
    # A chunk of the forecast holds at most FORECAST_CHUNK windows, however many are scored.
    assert model_job_mb(small, None) == model_job_mb(small, 24334) > model_job_mb(small, 12)


def test_the_memory_estimate_counts_a_batch_of_at_most_the_training_windows():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    base = config["base"]
    huge, batch24 = (resolve_variant(base, {"batch_size": b}, "t") for b in (100_000, 24))
    assert model_job_mb(huge, 12, train_windows=24) == model_job_mb(batch24, 12, train_windows=24)
    assert model_job_mb(huge, 12) > 100 * model_job_mb(huge, 12, train_windows=24)  # all windows: a full batch
    mirrored = resolve_variant(base, {"batch_size": 100_000, "mirror": True}, "t")
    assert model_job_mb(mirrored, 12, train_windows=24) == model_job_mb(
        resolve_variant(base, {"batch_size": 48, "mirror": True}, "t"), 12, train_windows=24)
    # So a batch larger than every subset's training windows is no reason to refuse the study.
    config["base"]["batch_size"] = 100_000
    Study.from_config(config)


def test_the_memory_estimate_counts_the_network_inputs_of_the_training_and_validation_windows():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    base = {**config["base"], "architecture": "cellwise", "mirror": False}
    plain, mirrored = (resolve_variant(base, {"mirror": m}, "t") for m in (False, True))
    channels = len(channel_names(plain.features))
    inputs = model_job_parts(plain, 12, train_windows=1000, val_windows=200)["inputs"]
    assert inputs == pytest.approx(1200 * plain.lattice.n_states * channels * 4 / 2 ** 20)
    assert model_job_parts(mirrored, 12, 1000, 200)["inputs"] == pytest.approx(
        2200 * plain.lattice.n_states * channels * 4 / 2 ** 20)
    assert model_job_parts(plain, 12)["inputs"] == 0 == model_job_parts(plain, 12, 0, 0)["inputs"]
    dense = resolve_variant({**base, "architecture": "dense"}, {}, "t")  # one input per pooled block
    assert 0 < model_job_parts(dense, 12, 1000, 200)["inputs"] < inputs
    # A subset whose inputs alone exceed the rule's memory is refused at startup, naming them.
    config["base"].update(architecture="cellwise")
    config["subsets"]["tiny_all"]["train"] = 2_000_000
    with pytest.raises(ValueError, match=r"ablations\.\w+: a model job \(subset tiny_all\).*network inputs"):
        Study.from_config(config)


def test_the_schema_name_pattern_is_the_study_name_pattern():
    schema = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    assert schema["$defs"]["name"]["pattern"] == NAME_PATTERN


def test_importing_the_study_and_building_it_needs_no_torch():
    code = ("import sys; from conftest import load_config; from medirl.study import Study; "
            "Study.from_config(load_config()); assert 'torch' not in sys.modules, 'torch imported'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=str(__import__("conftest").REPO / "tests"))
    assert done.returncode == 0, done.stderr[-2000:]


def test_keep_models_is_a_product_of_lists_and_null_keeps_none():
    config = copy.deepcopy(load_config())
    study = Study.from_config(config)
    keep = config["keep_models"]
    # Of the product, the runs the study has (original does not run on the default study's benchmark sample).
    assert {(r.method, r.seed, r.subset) for r in study.kept_runs()} == {
        (v, s, sub) for v in keep["variants"] for s in keep["seeds"] for sub in keep["subsets"]
        if v in study.subset_variants[sub]}
    assert ("extended", 0, "benchmark") in {(r.method, r.seed, r.subset) for r in study.kept_runs()}
    config["keep_models"] = {"seeds": [1]}  # every variant and subset, seed 1
    kept = Study.from_config(config).kept_runs()
    assert kept == [r for r in study.model_runs() if r.seed == 1]
    config["keep_models"] = None
    assert Study.from_config(config).kept_runs() == []


def test_subset_seeds_give_a_subset_its_own_seeds():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config.update(seeds=[0, 1], subset_seeds={"tiny_all": [3]})
    study = Study.from_config(config)
    seeds = {(c.subset, c.seed) for c in study.cells()}
    assert seeds == {("tiny", 0), ("tiny", 1), ("tiny_all", 3), ("tiny_val", 0), ("tiny_val", 1)}
    assert {(r.subset, r.seed) for r in study.model_runs()} <= seeds
    assert study.every_seed == [0, 1, 3]
    config["keep_models"] = {"seeds": [3]}  # a seed of one subset only is a known seed
    assert {(r.subset, r.seed) for r in Study.from_config(config).kept_runs()} == {("tiny_all", 3)}


def test_job_cost_counts_the_scored_windows_of_a_val_scored_subset():
    config = load_config("config/quick.yaml")
    config["subsets"]["tiny_val"] = {"train": 24, "val": 500, "score_on": "val"}
    study = Study.from_config(config)
    cost = {job.subset: study.job_cost(job) for job in study.model_jobs()
            if job.variant == REFERENCE and job.dataset == "eth_ucy"}
    lattice = study.variants[REFERENCE].lattice
    per_window = lattice.n_states * lattice.n_actions / 1e6
    epochs = study.variants[REFERENCE].train.epochs
    assert cost["tiny_val"] == pytest.approx(per_window * (24 * epochs + 500))   # val windows are the scored ones
    assert cost["tiny"] == pytest.approx(per_window * (24 * epochs + 12))


def test_job_cost_counts_the_windows_of_a_built_in_subset_named_in_the_config():
    config = load_config("config/quick.yaml")
    config["subsets"]["named"] = "seed_scale"  # the built-in's 100 training and 40 test windows
    study = Study.from_config(config)
    job = ModelJob("eth_ucy", "zara1", "named", REFERENCE)
    lattice, epochs = study.variants[REFERENCE].lattice, study.variants[REFERENCE].train.epochs
    assert study.job_cost(job) == pytest.approx(lattice.n_states * lattice.n_actions / 1e6 * (100 * epochs + 40))


def test_the_study_keeps_its_subsets_statistics_and_overrides_parsed():
    config = load_config("config/quick.yaml")
    study = Study.from_config(config)
    assert study.subset_configs["tiny"] == SubsetConfig(train=24, val=8, test=12, name="tiny")
    assert study.subset_configs["tiny_all"].test is None and study.scores_on("tiny_val") == "val"
    assert study.stats == StatsConfig(n_boot=200, n_perm=200)
    assert study.overrides["no_discount"] == {"gamma": 1.0} and study.overrides[REFERENCE] == {}


def test_baselines_come_from_the_config_and_each_job_sees_only_its_entry():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    assert {n: b.to_dict() for n, b in Study.from_config(config).baselines.items()} == config["baselines"]
    assert dict(Study.from_config(config).baselines) == dict(BASELINES)  # the code default is the shipped entries
    config["baselines"]["cvm_s_10"] = {"kind": "cvm_s", "heading_sd_deg": 10}
    study = Study.from_config(config)
    assert list(study.baselines) == ["cv", "linear", "cv_sampled", "cvm_s", "cvm_s_10"]
    assert {r.method for r in study.baseline_runs()} == set(study.baselines)
    assert len(study.baseline_runs()) == len(study.cells()) * 5
    assert study.baseline_params("cvm_s_10") == {"entry": {"kind": "cvm_s", "heading_sd_deg": 10},
                                                 "sampler": study.sampler}
    assert study.baseline_params(ANCHOR) == {"entry": {"kind": "cv"}, "sampler": {}}  # the sampler is not its input
    assert set(study.sampler) == {"n_samples", "draws", "reduction", "kde_samples"}


def test_an_entry_that_extends_another_is_that_entry_with_its_own_keys_on_top():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    config["ablations"]["ext_a"] = {"extends": "extended", "mirror": False, "label": "A"}
    config["ablations"]["ext_b"] = {"extends": "ext_a", "gamma": 0.9}
    study = Study.from_config(config)
    extended = study.settings["extended"]
    assert study.settings["ext_a"] == {**extended, "mirror": False}
    assert study.settings["ext_b"] == {**extended, "mirror": False, "gamma": 0.9}  # a chain resolves in turn
    assert study.variants["ext_b"] == resolve_variant(study.base, {**study.overrides["extended"], "mirror": False,
                                                                   "gamma": 0.9}, "x")
    assert {v: study.parents[v] for v in ("ext_a", "ext_b")} == {"ext_a": "extended", "ext_b": "ext_a"}
    assert study.labels["ext_a"] == "A" and "ext_b" not in study.labels
    assert study.own_changes("ext_a") == {"mirror": False} and study.own_changes("ext_b") == {"gamma": 0.9}
    assert study.own_changes("no_discount") == {"gamma": 1.0}
    # summary.csv pairs every method with the references and with each entry another one extends.
    assert study.compared_with == (REFERENCE, ANCHOR, "extended", "extended_no_choice", "ext_a")
    assert study.summary_stats.references == study.compared_with and study.summary_stats.n_boot == study.stats.n_boot
    plain = load_config()  # the default study without the extension's parts: no entry extends another
    plain["ablations"] = {name: entry for name, entry in plain["ablations"].items() if "extends" not in entry}
    plain["ablations"]["extended"]["deterministic_from"] = []  # it names one of the parts
    plain["subset_variants"]["benchmark"] = ["extended"]
    assert Study.from_config(plain).compared_with == (REFERENCE, ANCHOR) and Study.from_config(plain).parents == {}
    assert Study.from_config(load_config()).compared_with == (REFERENCE, ANCHOR, "extended", "extended_no_choice")
    # benchmark_table_only.yaml runs children of extended and of extended_no_choice (extended_no_blend and
    # extended_king_moves on the benchmark subset), so both are paired with; an extended entry none of whose
    # children runs is not.
    table_only_config = load_config("config/benchmark.yaml", "config/benchmark_table_only.yaml")
    assert Study.from_config(table_only_config).compared_with == (REFERENCE, ANCHOR, "extended", "extended_no_choice")
    table_only_config["subset_variants"]["benchmark"] = ["original", "extended"]
    table_only = Study.from_config(without_the_choice(table_only_config))  # so extended_king_moves need not run
    assert table_only.parents and table_only.compared_with == (REFERENCE, ANCHOR)


def test_an_ablation_of_the_scene_channels_does_not_run_where_there_are_no_scene_maps():
    config = copy.deepcopy(load_config("config/quick.yaml"))
    channels = [c for c in config["ablations"]["extended"]["channels"] if c != "scene"]
    config["ablations"]["ext_no_scene"] = {"extends": "extended", "channels": channels}
    study = Study.from_config(config)
    assert study.datasets["thor_magni"].scene_context is None and study.datasets["eth_ucy"].scene_context is not None
    ran = {(r.dataset, r.method) for r in study.model_runs()}
    assert ("eth_ucy", "ext_no_scene") in ran and ("thor_magni", "ext_no_scene") not in ran
    assert "(no scene maps) ext_no_scene is extended without its scene channels" in study.skip_reason(
        "thor_magni", "ext_no_scene")
    config["ablations"]["ext_no_sam"] = {"extends": "extended", "channels": [c for c in channels if c != "sam"]}
    assert Study.from_config(config).applies("thor_magni", "ext_no_sam")  # a change that the data carry
