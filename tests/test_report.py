"""The HTML report rendered from a small synthetic results tree."""

from __future__ import annotations

import base64
import dataclasses
import html as htmllib
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import jinja2
import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import load_config
from factories import random_walkers, run_record
from medirl import aggregate, report, study
from medirl.blend import GRID, BlendFit
from medirl.choice import DeterministicChoice
from medirl.data.windows import SplitData, file_identity
from medirl.layout import LOSSES_CSV, MODEL_JSON
from medirl.report import figures
import matplotlib.pyplot as plt  # noqa: E402  (after medirl.report.figures chose the Agg backend)
from medirl.report.figures import ANCHOR_GREY, BASELINE_GREY, palette
from medirl.report.page import forecast_words
from medirl.settings import PredictConfig
from medirl.report.published import BEST_OF_20, EXTENSION_NOTE, KDE_NLL, RAW, clustered, sampled_baselines

SAMPLED_BASELINES = sampled_baselines(study.BASELINES)  # the default study's, config/config.yaml's

VARIANTS = ("original", "no_hidden_layer", "no_state_dim", "mse_loss", "extended")
PANELS = (("eth_ucy", "eth"), ("eth_ucy", "hotel"), ("thor_magni", "scenario5"))
SUBSETS = ("seed_scale", "full")
SEEDS = (0, 1)
# Per-method mean shift of the ADE (m) relative to the original variant.
# extended (this project's extension) is the lowest of all, but is not ranked with the paper's variants.
# An ablation of the extension that test_report_parts.py runs is shifted as extended is.
SHIFT = {"original": 0.0, "no_hidden_layer": 0.15, "no_state_dim": -0.15, "mse_loss": 0.0, "extended": -0.2,
         "extended_no_blend": -0.2, "cv": 0.05, "linear": 0.3, **{b: 0.05 for b in SAMPLED_BASELINES}}


def study_config(subset_seeds: dict | None = None, scored_on: dict | None = None, **changes) -> dict:
    """The tiny study's config: the shipped datasets and :data:`VARIANTS` (their shipped entries) on
    :data:`PANELS`, :data:`SUBSETS` and :data:`SEEDS`; ``subset_seeds`` gives a subset other seeds
    (config ``subset_seeds``), ``scored_on`` maps a subset to ``val`` when it is scored on validation
    windows; ``changes`` replace top-level keys."""
    config = load_config()
    subsets = {"seed_scale": {"train": 100, "val": 30, "test": 40}, "full": {"train": None, "val": None, "test": None}}
    for name, on in (scored_on or {}).items():
        subsets[name] = {**{k: v for k, v in subsets[name].items() if on == "test" or k != "test"}, "score_on": on}
    ablations = {v: config["ablations"][v] for v in VARIANTS}
    if "val" in (scored_on or {}).values():  # a fitted blend weight would be chosen on the scored windows
        ablations["extended"] = {**ablations["extended"], "cv_blend": 0.5}
    config.update(splits={"eth_ucy": ["eth", "hotel"], "thor_magni": ["scenario5"]}, subsets=subsets,
                  seeds=list(SEEDS), subset_seeds=subset_seeds or {}, subset_variants={}, keep_models=None,
                  ablations=ablations, stats={"n_boot": 200, "n_perm": 200},
                  base={**config["base"], "oversample": 200}, report={})
    config.update(changes)
    # The shipped extended may take its deterministic forecast from extended_king_moves (deterministic_from): not
    # where the tiny study does not run that entry.
    config["ablations"] = {name: ({**entry, "deterministic_from": []}
                                  if set(entry.get("deterministic_from") or ()) - set(config["ablations"]) else entry)
                           for name, entry in config["ablations"].items()}
    return config


def make_study(root: Path, n_windows: int = 30, **config_changes) -> dict:
    """Write eval CSVs, losses.csv + model.json of every run of a tiny study (:func:`study_config`
    with ``config_changes``) and its tables; return render_report kwargs.

    ``full`` has ``n_windows`` windows per seed, ``seed_scale`` half of them; every method of a cell
    is scored on the same windows, its ADE shifted by :data:`SHIFT`. Without z, no_state_dim is not
    applicable on eth_ucy (the study leaves it out).
    """
    config = study_config(**config_changes)
    grid = study.Study.from_config(config)
    rng = np.random.default_rng(7)
    eval_files, loss_files = [], []
    cell_runs: dict[study.Cell, list[study.RunKey]] = {}
    for run in grid.runs():
        cell_runs.setdefault(run.cell(), []).append(run)
    draws = {}
    for cell in grid.cells():
        n = n_windows if cell.subset == "full" else n_windows // 2
        ids = [f"{cell.split}:{cell.seed}:{i}" for i in range(n)]
        # The cell's windows (rule draw): the report reads the test windows' conditions from them.
        test = dataclasses.replace(random_walkers(n, seed=cell.seed), window_id=np.array(ids))
        draws[cell] = root / "draws" / f"{cell.dataset}_{cell.split}_{cell.subset}_{cell.seed}.npz"
        draws[cell].parent.mkdir(parents=True, exist_ok=True)
        SplitData(train=test, val=test, test=test).save(draws[cell], identity=file_identity(cell))
        base = rng.gamma(4.0, 0.1, n) + 0.2
        nonlinear = rng.random(n) < 0.6
        for run in cell_runs[cell]:
            ade = np.abs(base + SHIFT.get(run.method, 0.05) + rng.normal(0, 0.02, n))
            model = run.method in grid.variants
            sampled = model or run.method in sampled_baselines(grid.baselines)  # has best-of-20 columns
            df = pd.DataFrame({
                "window_id": ids, "ade": ade, "fde": 2.1 * ade, "nonlinear": nonlinear.astype(int),
                "ade_best20": 0.7 * ade if sampled else np.nan, "fde_best20": 1.3 * ade if sampled else np.nan,
                "ade_best20_raw": 0.8 * ade if sampled else np.nan,
                "fde_best20_raw": 1.5 * ade if sampled else np.nan,
                "kde_nll": 2.0 + ade if sampled else np.nan,
                "accuracy": rng.random(n) if model else np.nan,
            })
            path = root / "eval" / f"{run.path()}.csv"
            path.parent.mkdir(parents=True, exist_ok=True)
            df.to_csv(path, index=False)
            eval_files.append(path)
            if model:
                loss_files.append(write_training(root / "train" / run.path(), run, rng, grid.variants[run.method]))
    tables = root / "tables"
    per_window = aggregate.load_per_window(eval_files)
    aggregate.aggregate_metrics(per_window, tables / "metrics.csv", scored_on=grid.scored_on)
    aggregate.summary_table(per_window, grid.summary_stats, tables / "summary.csv", scored_on=grid.scored_on)
    checksums = root / "eth_ucy.sha256"
    checksums.write_text("ab" * 32 + "  eth_ucy_sgan_split/all_data/biwi_eth.txt\n")
    bench = root / "benchmarks" / "train.tsv"
    bench.parent.mkdir()
    bench.write_text("s\th:m:s\tmax_rss\n3.5\t0:00:03\t120.0\n")
    provenance = report.collect_provenance(config, repo_dir=root, checksum_files=[checksums], benchmark_files=[bench])
    return dict(study=grid, config=config, metrics_csv=tables / "metrics.csv", summary_csv=tables / "summary.csv",
                eval_files=eval_files, loss_files=loss_files, out_html=root / "report.html",
                assets_dir=root / "assets", provenance=provenance, draws=draws)


#: The blend weight a ``cv_blend: fit`` run of the tiny study fitted, per split (plus 0.05 per seed).
FITTED_WEIGHT = {"eth": 0.4, "hotel": 0.5, "scenario5": 0.2}


def fitted(run: study.RunKey) -> BlendFit:
    """The tiny study's fit of a ``cv_blend: fit`` run: :data:`FITTED_WEIGHT` and a validation ADE lowest there."""
    weight = round(FITTED_WEIGHT[run.split] + 0.05 * run.seed, 2)
    return BlendFit(weight=weight, grid=GRID, val_ade=tuple(0.3 + abs(w - weight) for w in GRID), n_val=30,
                    seconds=0.2)


def write_training(run_dir: Path, run: study.RunKey, rng: np.random.Generator, variant=None) -> Path:
    """A model run's losses.csv (seeds stop at different epochs, as early stopping does) and model.json; a run
    of a ``cv_blend: fit`` ``variant`` records its :func:`fitted` weight."""
    run_dir.mkdir(parents=True, exist_ok=True)
    epochs = np.arange(1, 6 + run.seed)
    loss = (10.0 if run.method == "mse_loss" else 50.0) * np.exp(-0.3 * epochs) + rng.random(epochs.size)
    pd.DataFrame({"epoch": epochs, "train_loss": loss, "val_loss": loss * 1.1}).to_csv(run_dir / LOSSES_CSV,
                                                                                       index=False)
    fit = fitted(run) if variant is not None and variant.predict.fits_cv_blend else None
    choice = chosen(run, variant.predict.deterministic_from) if variant is not None else None
    (run_dir / MODEL_JSON).write_text(run_record(train_seconds=12.5 + run.seed, cv_blend_fit=fit,
                                                 deterministic_choice=choice).to_json())
    return run_dir / LOSSES_CSV


def chosen(run: study.RunKey, names: tuple[str, ...]) -> DeterministicChoice | None:
    """The tiny study's choice of a run with ``deterministic_from`` ``names``: the first named entry's network on
    hotel seed 1, its own elsewhere (None without names)."""
    if not names:
        return None
    other = run.split == "hotel" and run.seed == 1
    candidates = (run.method, *names)
    return DeterministicChoice(candidates=candidates, weights=(0.5,) * len(candidates),
                               val_ade=(0.3,) + (0.2 if other else 0.4,) * len(names), n_val=30,
                               chosen=names[0] if other else run.method)


class _Tags(HTMLParser):
    """Collects every tag with its attributes."""

    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    kwargs = make_study(root)
    return kwargs, report.render_report(**kwargs)


def _row_with(html: str, *texts: str) -> bool:
    """True when one table row of ``html`` holds every one of ``texts``."""
    return any(all(t in row for t in texts) for row in re.findall(r"<tr\b.*?</tr>", html, re.S))


def test_report_has_every_section(rendered):
    kwargs, out = rendered
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))  # labels hold apostrophes
    for heading in ("Results per variant", "Training curves of all variants", "Ranking",
                    "Results reproducing original paper", "Statistics", "ETH/UCY benchmark",
                    "Which hypotheses held", "Not applicable variants", "Metric definitions", "Provenance",
                    "References"):
        assert f">{heading}</h2>" in html, heading
    for v in VARIANTS:
        assert f'id="variant-{v}"' in html
        assert f"Epoch Training Loss: {report.label(v)}" in html or f"Epoch Training Loss of {report.label(v)}" in html
    # Published numbers appear labelled, never as this run's rows.
    assert "reported by others: Social-LSTM" in html and "0.72 / 1.54" in html
    # The published numbers sit in the reproduction table, in the rows they belong to.
    assert _row_with(html, "Fahad, Chen & Guo 2018 (reported)", "<td>96.6</td>", "<td>0.40</td>")
    assert _row_with(html, f'<td class="l">{report.label(study.REFERENCE)}</td>', '<td class="others">1.12</td>')
    assert "The ranking from lowest displacement to highest displacement is as follows:" in html
    # Provenance pieces.
    assert "biwi_eth.txt" in html and "ab" * 32 in html and "numpy" in html
    # The study's config, printed whole as YAML.
    printed = re.search(r"<h3>Study config</h3>\s*<pre>(.*?)</pre>", html, re.S)
    assert printed and yaml.safe_load(printed.group(1)) == kwargs["config"]


def test_seed_notes_name_the_subsets_when_their_seed_counts_differ(rendered, tmp_path):
    _, out = rendered
    assert f"This study trained {len(SEEDS)} seed(s) per variant" in out.html.read_text(encoding="utf-8")
    kwargs = make_study(tmp_path, subset_seeds={"full": (0,)})
    html = report.render_report(**kwargs).html.read_text(encoding="utf-8")
    assert "The full subset trained 1 seed(s) per variant" in html
    assert f"The seed_scale subset trained {len(SEEDS)} seed(s) per variant" in html
    assert "This study trained" not in html


def test_report_is_self_contained(rendered):
    _, out = rendered
    html = out.html.read_text(encoding="utf-8")
    parser = _Tags()
    parser.feed(html)
    imgs = [a for t, a in parser.tags if t == "img"]
    # 2 per variant + all curves + differences to original and to cv + the conditions figure.
    assert len(imgs) == 2 * len(VARIANTS) + 1 + 2 + 1
    for a in imgs:
        assert a["src"].startswith("data:image/png;base64,")
        png = base64.b64decode(a["src"].split(",", 1)[1])
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 2000
    for tag, attrs in parser.tags:
        assert tag not in ("script", "link", "iframe"), tag
        for key in ("src", "href"):
            value = attrs.get(key)
            if value is not None:
                assert value.startswith(("data:", "#")), (tag, key, value[:60])
    assert not re.search(r"url\(\s*['\"]?http", html)


def test_numbers_come_from_the_tables(rendered):
    kwargs, out = rendered
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    summary = pd.read_csv(kwargs["summary_csv"])
    row = summary[(summary.dataset == "thor_magni") & (summary.subset == "full") & (summary.metric == "ade")
                  & (summary.method == "no_state_dim")].iloc[0]
    assert f"{row['mean']:.3f} [{row['ci_lo']:.3f}, {row['ci_hi']:.3f}]" in html
    ranking = pd.read_csv(out.tables["ranking"])
    thor = ranking[(ranking.dataset == "thor_magni") & (ranking.kind == "variant")]
    # The constructed shifts order the variants: no_state_dim lowest, no_hidden_layer highest.
    assert thor["method"].iloc[0] == "no_state_dim" and thor["method"].iloc[-1] == "no_hidden_layer"
    sentence = report.ranking_sentence(ranking, "thor_magni", "scenario5")
    assert sentence in html


def test_hypotheses_and_not_applicable(rendered):
    kwargs, out = rendered
    hyp = pd.read_csv(out.tables["hypotheses"])
    get = lambda v, d, s: hyp[(hyp.variant == v) & (hyp.dataset == d) & (hyp.split == s)]["verdict"].iloc[0]  # noqa: E731
    assert get("no_state_dim", "thor_magni", "scenario5") == "held"       # constructed -0.15 m
    assert get("no_hidden_layer", "eth_ucy", "eth") == "held"             # constructed +0.15 m
    assert get("no_state_dim", "eth_ucy", "hotel") == "not applicable"
    assert get("leaky_relu", "eth_ucy", "eth") == "not run"
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    # The study's reason, in the row of that variant and dataset.
    reason = kwargs["study"].not_applicable[("eth_ucy", "no_state_dim")]
    assert "(no height z recorded)" in reason and _row_with(html, "eth_ucy/hotel", f"not applicable: {reason}")
    # The power of each judged cell: CI half-width and the 80 %-power detectable effect (2.8 SE).
    row = hyp[(hyp.variant == "no_hidden_layer") & (hyp.split == "eth")].iloc[0]
    assert row["ci_half_width"] == pytest.approx((row["diff_hi"] - row["diff_lo"]) / 2)
    assert row["mde80"] == pytest.approx(2.8016 * row["ci_half_width"] / 1.95996, rel=1e-4)
    assert f"detectable: {row['mde80']:.3f} m" in html


def test_the_detectable_effect_reads_the_study_s_ci_level(tmp_path):
    kwargs = make_study(tmp_path, n_windows=10, stats={"n_boot": 200, "n_perm": 200, "ci_level": 0.9})
    hyp = pd.read_csv(report.render_report(**kwargs).tables["hypotheses"])
    row = hyp[(hyp.variant == "no_hidden_layer") & (hyp.split == "eth")].iloc[0]
    assert row["mde80"] == pytest.approx(2.8016 * row["ci_half_width"] / 1.64485, rel=1e-4)  # a 90 % CI: 1.645 SE


def test_detectable_effect_hand_computed():
    from medirl.report.tables import detectable_effect
    half, mde = detectable_effect(-0.0196, 0.0196)    # a 95 % CI of +-1.96 SE with SE = 0.01
    assert half == pytest.approx(0.0196) and mde == pytest.approx(0.028016, rel=1e-4)
    assert detectable_effect(0.0, 0.1)[1] == pytest.approx(2 * detectable_effect(0.0, 0.05)[1])


def test_artifacts_written(rendered):
    _, out = rendered
    expected = {f"{k}_{v}" for v in VARIANTS for k in ("loss", "ade")} | {"loss_all", "diff_vs_original", "diff_vs_cv",
                                                                          "conditions"}
    assert set(out.figures) == expected
    for p in out.figures.values():
        assert p.read_bytes()[:4] == b"\x89PNG"
    assert set(out.tables) == {"ranking", "hypotheses", "parts", "benchmark", "reproduction", "run_times", "fitted_blend",
                               "conditions"}
    times = pd.read_csv(out.tables["run_times"])
    assert np.allclose(times["train_seconds"], 13.0)  # seeds 0 and 1: 12.5, 13.5


def test_benchmark_mean_needs_all_five_splits(rendered):
    _, out = rendered
    bench = pd.read_csv(out.tables["benchmark"])
    cv = bench[(bench.method == "cv") & (bench.forecast == "deterministic")].iloc[0]
    assert np.isfinite(cv["eth_ade"]) and np.isnan(cv["univ_ade"]) and np.isnan(cv["mean_ade"])


def test_report_config_errors():
    assert report.ReportConfig.from_dict({"headline_subset": "full"}).headline_subset == "full"
    with pytest.raises(ValueError, match=r"report\.headlin_subset: unknown key"):
        report.ReportConfig.from_dict({"headlin_subset": "full"})
    with pytest.raises(ValueError, match=r"report\.dpi: expected an integer"):
        report.ReportConfig.from_dict({"dpi": "high"})
    with pytest.raises(ValueError, match=r"report\.dpi: must lie"):
        report.ReportConfig.from_dict({"dpi": 5})


def test_an_old_run_record_is_refused_naming_the_file(tmp_path):
    run = tmp_path / "train" / "eth_ucy" / "eth" / "full" / "original" / "seed0"
    run.mkdir(parents=True)
    pd.DataFrame({"epoch": [1], "train_loss": [1.0], "val_loss": [1.0]}).to_csv(run / "losses.csv", index=False)
    (run / "model.json").write_text(json.dumps({"seed": 0, "train_seconds": 2.5}))  # a record before RunRecord
    with pytest.raises(ValueError, match=re.escape(f"{run / 'model.json'}: not a run record of this version")
                       + r".*snakemake --cores 1 "):
        report.load_histories([run / "losses.csv"])
    (run / "model.json").write_text(run_record(train_seconds=2.5).to_json())
    hist, runs = report.load_histories([run / "losses.csv"])
    fit = list(report.inputs.FIT_COLUMNS) + [report.inputs.CHOICE_COLUMN]
    assert runs.drop(columns=fit).to_dict("records") == [{"dataset": "eth_ucy", "split": "eth", "subset": "full",
                                                          "method": "original", "seed": 0, "epochs": 1,
                                                          "train_seconds": 2.5}]
    assert runs[fit].isna().all().all()  # a run that fitted no blend weight and chose among no networks
    source = study.RunKey("eth_ucy", "eth", "full", "extended", 0)
    (run / "model.json").write_text(run_record(train_seconds=0.0, trained_by=source, epoch_seconds=()).to_json())
    assert np.isnan(report.load_histories([run / "losses.csv"])[1]["train_seconds"].iloc[0])  # it trained nothing
    assert list(hist.columns) == list(report.inputs.HISTORY_COLUMNS)
    misplaced = run.parent / "losses.csv"  # no seed{N} folder: the path does not name a run
    misplaced.write_text("epoch,train_loss,val_loss\n1,1.0,1.0\n")
    with pytest.raises(ValueError, match="losses.csv: not a"):
        report.load_histories([misplaced])


def test_report_without_the_reference_in_the_headline_subset(tmp_path):
    """Where the reference variant did not run (config subset_variants), comparisons with it are
    blank and hypotheses 'no reference', but the report still renders."""
    others = [v for v in VARIANTS if v != study.REFERENCE]
    kwargs = make_study(tmp_path, n_windows=10, subset_variants={"full": others})
    out = report.render_report(**kwargs, report_cfg=report.ReportConfig(headline_subset="full"))
    hyp = pd.read_csv(out.tables["hypotheses"])
    assert set(hyp[hyp.variant == "no_hidden_layer"]["verdict"]) == {"no reference"}  # no original to pair with
    eth = hyp[(hyp.dataset == "eth_ucy")]
    assert set(eth[eth.variant == "no_state_dim"]["verdict"]) == {"not applicable"}
    assert "not applicable: on eth_ucy (no height z recorded)" in out.html.read_text(encoding="utf-8")


def test_report_scope_follows_the_study(rendered):
    kwargs, _ = rendered
    summary = pd.read_csv(kwargs["summary_csv"])
    ablations = kwargs["config"]["ablations"]
    subsets = kwargs["config"]["subsets"]
    grid = study.Study.from_config(study_config(
        ablations={v: ablations[v] for v in ("mse_loss", study.REFERENCE, "no_hidden_layer")},
        subsets={s: subsets[s] for s in reversed(SUBSETS)}))
    scope = report.report_scope(report.study_rows(summary, grid), grid, report.ReportConfig())
    # Reference first, then the study's order; only its variants; baselines after the variants.
    assert scope.variants == (study.REFERENCE, "mse_loss", "no_hidden_layer")
    assert scope.methods == scope.variants + tuple(study.BASELINES) and scope.baselines == tuple(study.BASELINES)
    assert scope.subsets == SUBSETS[::-1] and scope.headline == "full"  # full has the most windows
    assert scope.panels == PANELS  # ETH/UCY splits in benchmark order (eth before hotel)
    assert scope.reference == study.REFERENCE and scope.references == study.REFERENCES
    assert scope.not_applicable == {}  # no_state_dim is not a variant of this study
    full = report.report_scope(summary, kwargs["study"], report.ReportConfig(headline_subset="seed_scale"))
    assert full.headline == "seed_scale" and full.not_applicable == kwargs["study"].not_applicable
    assert list(full.not_applicable) == [("eth_ucy", "no_state_dim")]
    with pytest.raises(ValueError, match=r"report\.headline_subset: 'tiny' was not run"):
        report.report_scope(summary, grid, report.ReportConfig(headline_subset="tiny"))
    # A split the study does not run has no rows, nor a panel.
    one_split = study.Study.from_config(study_config(splits={"eth_ucy": ["eth"]}))
    assert report.report_scope(report.study_rows(summary, one_split), one_split,
                               report.ReportConfig()).panels == (("eth_ucy", "eth"),)


def test_the_page_covers_the_study_it_is_given(rendered, tmp_path):
    """The study passed in, not the config printed, decides what the page shows: an ablation and a
    subset removed from it are not on the page, and the subsets' sizes are the study's."""
    kwargs, _ = rendered
    subsets = {"seed_scale": {"train": 7, "val": 3, "test": 5}}  # full (the larger subset) removed
    grid = study.Study.from_config(study_config(ablations={v: kwargs["config"]["ablations"][v]
                                                           for v in VARIANTS if v != "mse_loss"}, subsets=subsets))
    out = report.render_report(**{**kwargs, "study": grid, "out_html": tmp_path / "r.html",
                                  "assets_dir": tmp_path / "assets"})
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    # (The published ranking and the paper's hypotheses still name it: they are the paper's.)
    ours = html[:html.index('id="reproducing"')] + html[html.index('id="statistics"'):html.index('id="scene"')]
    assert 'id="variant-mse_loss"' not in html and report.label("mse_loss") not in ours
    assert 'id="variant-no_hidden_layer"' in html and report.label("no_hidden_layer") in ours
    assert "mse_loss" not in set(pd.read_csv(out.tables["ranking"])["method"])
    assert "<h3>ADE, subset full" not in html and "Figures show the\n<b>seed_scale</b> subset" in html
    assert "Subsets: seed_scale: 7 training, 3 validation, 5 test windows per split, scored on test windows." in html


def test_the_reference_wording_follows_the_study(tmp_path):
    stats_cfg = {"n_boot": 200, "n_perm": 200, "references": [study.REFERENCE, study.ANCHOR, "no_hidden_layer"]}
    kwargs = make_study(tmp_path, n_windows=10, stats=stats_cfg)
    grid = dataclasses.replace(kwargs["study"], reference="no_hidden_layer")
    html = htmllib.unescape(report.render_report(**{**kwargs, "study": grid}).html.read_text(encoding="utf-8"))
    name = report.label("no_hidden_layer")
    assert f"this run, {name}" in html and f"ADE difference to {name}" in html and f"predicted ADE vs {name}" in html
    assert "this run, Original" not in html and "to Original" not in html and "vs Original" not in html
    # Its section comes first (the reference's place).
    assert html.index('id="variant-no_hidden_layer"') < html.index(f'id="variant-{study.REFERENCE}"')


def test_read_tables_names_the_bad_table(rendered, tmp_path):
    kwargs, _ = rendered
    metrics, summary = report.read_tables(kwargs["metrics_csv"], kwargs["summary_csv"])
    assert set(aggregate.KEYS) <= set(metrics.columns) and not summary.empty
    bad = tmp_path / "summary.csv"
    summary.drop(columns=["metric"]).to_csv(bad, index=False)
    with pytest.raises(ValueError, match=r"summary\.csv: empty or missing columns \['metric'\]"):
        report.read_tables(kwargs["metrics_csv"], bad)


def test_template_ships_with_the_package(rendered, tmp_path):
    """The default template is package data; a template file given instead replaces it."""
    from importlib.resources import files

    assert files("medirl.report").joinpath("templates", "report.html.j2").is_file()
    custom = tmp_path / "mine.html.j2"
    custom.write_text("<p>{{ headline }} {{ anchor }}</p>")
    assert report.render_page({"headline": "full", "anchor": study.ANCHOR}, custom) == f"<p>full {study.ANCHOR}</p>"
    # The packaged template: StrictUndefined, so a missing key is an error, not a blank.
    with pytest.raises(jinja2.UndefinedError, match="'title' is undefined"):
        report.render_page({}, None)


def test_every_baseline_has_a_label():
    # A display label of its own (not the method key), and no two alike.
    labels = [report.label(b) for b in study.BASELINES]
    assert all(lab != b for lab, b in zip(labels, study.BASELINES)) and len(set(labels)) == len(labels)
    assert report.label(study.ANCHOR) == "Constant velocity"
    assert report.label(study.REFERENCE) == "Original" and report.label("new_ablation") == "new_ablation"


def test_best_of_20_is_labelled_per_agent(rendered):
    """This run's best-of-20, raw and clustered, is the per-agent minimum, beside the sampled baselines, each row
    labelled with its convention; Social-GAN's is per scene and CVM-S's published number is on partial futures."""
    _, out = rendered
    assert SAMPLED_BASELINES, "medirl.study.BASELINES has no sampled baseline for the best-of-20 rows"
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    bench = pd.read_csv(out.tables["benchmark"])
    ran_on_eth_ucy = [v for v in VARIANTS if v != "no_state_dim"]  # no_state_dim: not applicable there
    # Row groups in order: deterministic, raw best-of-20, clustered best-of-20, KDE-NLL.
    groups = ["deterministic", RAW, clustered(200), KDE_NLL]
    assert list(dict.fromkeys(bench.forecast)) == groups
    methods = {g: list(bench[bench.forecast == g]["method"]) for g in groups}
    assert methods[RAW] == methods[KDE_NLL] == list(SAMPLED_BASELINES) + ran_on_eth_ucy
    # CVM-S keeps its raw draws (no clustered row); cv_sampled goes through the shared reduction.
    assert methods[clustered(200)] == ["cv_sampled"] + ran_on_eth_ucy and "cvm_s" in SAMPLED_BASELINES
    for b in SAMPLED_BASELINES:
        assert f"this run: {report.label(b)}, {RAW}" in html
        assert np.isfinite(bench[(bench.method == b) & (bench.forecast == KDE_NLL)]["eth_kde_nll"]).all()
    assert f"this run: {report.label(study.REFERENCE)}, best-of-20, 200 draws clustered to 20" in html
    # The statistics tables of the best-of-20 metrics say so in their heading.
    assert f"<h3>ADE, {BEST_OF_20}, subset full, scored on test windows</h3>" in html
    # The published Social-GAN row says it is a joint-sample minimum over a scene; CVM-S's, partial futures.
    assert ("reported by others: Social-GAN (SGAN-20VP-20), best-of-20: minimum over a whole scene's joint sample, "
            "not comparable with per-agent numbers") in html
    assert "reported by others: CVM-S, best-of-20 raw draws, scored on windows with partial futures" in html


def test_the_tables_and_the_page_show_the_study_s_own_baselines(tmp_path):
    """A baseline added in the config (a second CVM-S) is in every table its forecasts belong to,
    and one removed (linear, the default CVM-S) in none: the report reads the study's entries."""
    baselines = {"cv": {"kind": "cv"}, "cv_sampled": {"kind": "cv_sampled"},
                 "cvm_s_10": {"kind": "cvm_s", "heading_sd_deg": 10}}
    kwargs = make_study(tmp_path, n_windows=10, baselines=baselines)
    out = report.render_report(**kwargs)
    bench = pd.read_csv(out.tables["benchmark"])
    variants = [v for v in VARIANTS if v != "no_state_dim"]
    methods = {g: list(bench[bench.forecast == g]["method"]) for g in dict.fromkeys(bench.forecast)}
    assert methods["deterministic"] == ["cv", "cv_sampled", "cvm_s_10"] + variants
    assert methods[RAW] == methods[KDE_NLL] == ["cv_sampled", "cvm_s_10"] + variants
    assert methods[clustered(200)] == ["cv_sampled"] + variants  # CVM-S keeps its raw draws
    ranking = pd.read_csv(out.tables["ranking"])
    assert set(ranking[ranking.kind == "baseline"]["method"]) == {"cv", "cv_sampled", "cvm_s_10"}
    assert "linear" not in set(pd.read_csv(out.tables["reproduction"])["method"])
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    assert f"this run: CVM-S (Schöller et al. 2020) (cvm_s_10), {RAW}" in html
    assert "N(0, 10°) per sample" in html and "N(0, 25°)" not in html  # the entry's own heading noise
    colours = palette(["original", "cvm_s_10", "cv"], ("cv", "cvm_s_10"))
    assert colours["cvm_s_10"] == BASELINE_GREY and colours["original"] != BASELINE_GREY


def test_benchmark_cells_are_seed_means_with_their_standard_deviation(rendered):
    kwargs, out = rendered
    bench = pd.read_csv(out.tables["benchmark"])
    metrics = pd.read_csv(kwargs["metrics_csv"])
    full = metrics[(metrics.subset == "full") & (metrics.split == "eth")].set_index(["method", "seed"])
    for method, forecast, column, metric in (("original", RAW, "eth_ade", "ade_best20_raw"),
                                             ("cvm_s", KDE_NLL, "eth_kde_nll", "kde_nll"),
                                             ("cv", "deterministic", "eth_fde", "fde")):
        row = bench[(bench.method == method) & (bench.forecast == forecast)].iloc[0]
        per_seed = full.loc[method][metric]
        assert row["n_seeds"] == len(SEEDS) == len(per_seed)
        # (the tables are written with 6 significant digits)
        assert row[column] == pytest.approx(per_seed.mean(), rel=1e-5)
        assert row[column + "_sd"] == pytest.approx(per_seed.std(), rel=1e-4)
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    row = bench[(bench.method == "cv") & (bench.forecast == "deterministic")].iloc[0]
    assert f"{row['eth_ade']:.3f} ± {row['eth_ade_sd']:.3f} / {row['eth_fde']:.3f} ± {row['eth_fde_sd']:.3f}" in html


def test_extension_is_labelled_and_not_ranked_with_the_paper(rendered):
    _, out = rendered
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    assert report.label("extended") == f"Extended: {EXTENSION_NOTE}"
    # Only the extension carries the note.
    assert all(EXTENSION_NOTE not in report.label(v) for v in VARIANTS if v != "extended")
    assert f'<h3>{report.label("extended")} <small>(<code>extended</code>' in html  # its section heading
    ranking = pd.read_csv(out.tables["ranking"])
    ext = ranking[ranking.method == "extended"]
    assert set(ext["kind"]) == {"extension"} and ext["rank"].isna().all()
    thor = ranking[(ranking.dataset == "thor_magni") & (ranking.kind != "baseline")]
    assert thor.sort_values("ade")["method"].iloc[0] == "extended"  # lowest ADE, yet not rank 1
    sentence = report.ranking_sentence(ranking, "thor_magni", "scenario5")
    ranked, _, rest = sentence.partition("Not ranked with the paper's variants:")
    assert report.label("extended") not in ranked and rest.startswith(f" {report.label('extended')} scores")
    assert "below constant velocity" in rest
    # Nor is it among the paper's hypotheses.
    assert "extended" not in set(pd.read_csv(out.tables["hypotheses"])["variant"])


def test_scene_figures_are_embedded_with_their_captions(rendered, tmp_path):
    kwargs, out = rendered
    pngs = []
    for name in report.config.SCENE_FIGURES:  # any PNG stands in for the drawn figure
        pngs.append(tmp_path / f"{name}.png")
        pngs[-1].write_bytes(out.figures["loss_all"].read_bytes())
    html_path = tmp_path / "with_scene.html"
    again = report.render_report(**{**kwargs, "out_html": html_path, "assets_dir": tmp_path / "assets"},
                                 report_cfg=report.ReportConfig(scene_figure_split="zara1"), scene_figures=pngs)
    html = htmllib.unescape(again.html.read_text(encoding="utf-8"))
    for caption in report.config.SCENE_FIGURES.values():
        assert f"<figcaption>{caption}</figcaption>" in html
    assert html.count("<img ") == out.html.read_text(encoding="utf-8").count("<img ") + len(pngs)
    assert "Not drawn: set <code>report.scene_figure_split</code>" in out.html.read_text(encoding="utf-8")
    stray = tmp_path / "other.png"
    stray.write_bytes(pngs[0].read_bytes())
    with pytest.raises(ValueError, match="other.png: not a scene figure"):
        report.render_report(**{**kwargs, "out_html": html_path, "assets_dir": tmp_path / "assets"},
                             scene_figures=[stray])


def test_a_subset_scored_on_validation_is_labelled_and_kept_apart_from_published_numbers(tmp_path):
    """A val-scored headline is flagged at the top; a val-scored benchmark has no published rows and no CV check."""
    kwargs = make_study(tmp_path, scored_on={"full": "val"})
    html = htmllib.unescape(report.render_report(**kwargs, report_cfg=report.ReportConfig(headline_subset="full"))
                            .html.read_text(encoding="utf-8"))
    top = html[:html.index('id="results"')]
    assert 'id="scored-on-val"' in top and "The headline subset <b>full</b> is" in top
    assert "<h3>ADE, subset full, scored on validation windows of the training scenes" in html
    assert "ADE, subset seed_scale (test windows)" in html
    assert "reported by others: Social-LSTM" not in html and "Protocol check" not in html
    # The same study scored on test windows shows neither warning, and does show the published rows.
    test_html = htmllib.unescape(report.render_report(**{**make_study(tmp_path / "t"), "out_html": tmp_path / "t.html"},
                                                      report_cfg=report.ReportConfig(headline_subset="full"))
                                 .html.read_text(encoding="utf-8"))
    assert 'id="scored-on-val"' not in test_html and "reported by others: Social-LSTM" in test_html
    # Each subset's sizes are stated, and the replication-sized grid is labelled as such.
    assert ("seed_scale: 100 training, 30 validation, 40 test windows per split, scored on test windows "
            "(the replication's size: 100 training and 40 test windows)") in test_html
    assert "full: all training, all validation, all test windows per split" in test_html


def test_a_benchmark_subset_with_capped_test_windows_is_labelled_a_sample_and_skips_the_protocol_check(tmp_path):
    """The default study scores a sample of each split's test windows: the page says so, keeps the
    published rows (marked as means over every window) and leaves out the check that needs every window."""
    def render(root: Path, test: int | None) -> str:
        subsets = {"seed_scale": {"train": 100, "val": 30, "test": 40}, "full": {"train": 50, "val": 10, "test": test}}
        kwargs = make_study(root, subsets=subsets)
        return htmllib.unescape(report.render_report(**kwargs, report_cfg=report.ReportConfig(benchmark_subset="full"))
                                .html.read_text(encoding="utf-8"))

    sampled, every = render(tmp_path / "capped", 25), render(tmp_path / "all", None)
    assert 'id="bench-sampled"' in sampled and "scores at most\n25 test windows per split" in sampled
    assert "subset <b>full</b> (at most 25 test windows per split)" in sampled
    assert "reported by others: Social-LSTM" in sampled and "Protocol check" not in sampled
    assert 'id="bench-sampled"' not in every and "subset <b>full</b> (every test window)" in every
    assert "Protocol check" in every
    # The tiny study runs eth and hotel only: the other splits read "not run", not a failed check.
    assert _row_with(every, '<td class="l">eth</td>', "<td>NO</td>")
    for split in ("univ", "zara1", "zara2", "mean"):
        assert _row_with(every, f'<td class="l">{split}</td>', "<td>not run</td>"), split


@pytest.mark.parametrize("figsize", [(8.0, 4.6), (10.4, 8.8)])
def test_a_long_figure_title_is_wrapped_inside_the_figure(figsize):
    fig, ax = plt.subplots(figsize=figsize)
    ax.plot([0, 1], [0, 1])
    name = "Extended: this project's extension (not the paper's model), eth_ucy/zara1/benchmark/extended/seed0"
    figures.figure_title(fig, f"Learned reward: {name} {name}")
    fig.tight_layout()
    fig.canvas.draw()
    box, frame = fig._suptitle.get_window_extent(), fig.bbox
    assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1, (box, frame)
    assert "\n" in fig._suptitle.get_text()
    plt.close(fig)


def test_a_saved_figure_holds_every_text_it_draws(tmp_path):
    """A tick label wider than the left margin and a long title are inside the saved PNG."""
    fig, (ax,) = figures._grid(1)
    ax.set_yticks([0, 1], ["no_hidden_layer_and_a_long_user_name", "x"])
    figures.figure_title(fig, "Average Displacement: " + "a long display name of a variant " * 5)
    box = fig.get_tightbbox(fig.canvas.get_renderer())  # inches, every artist drawn
    assert box.x0 < 0  # the tick label sticks out of the figure as laid out
    figures._png(fig, tmp_path / "f.png", dpi=100)
    height, width = plt.imread(tmp_path / "f.png").shape[:2]
    assert width >= box.width * 100 and height >= box.height * 100, ((width, height), box)


def test_every_variant_gets_its_own_colour_and_no_baseline_grey():
    for n in (7, 9, 14):
        variants = [f"v{i}" for i in range(n)]
        colours = palette(variants + ["cv", "linear"], ("cv", "linear"))
        shades = [tuple(round(c, 3) for c in colours[v]) for v in variants]
        assert len(set(shades)) == n
        for c in shades:  # a grey has equal channels
            assert max(c) - min(c) > 0.05, c
        assert colours["cv"] == ANCHOR_GREY and colours["linear"] == BASELINE_GREY


def test_an_ablation_entry_s_label_names_it_on_the_page_and_is_no_setting(tmp_path):
    ablations = {**{v: load_config()["ablations"][v] for v in VARIANTS},
                 "gamma_half": {"gamma": 0.5, "label": "Half discount"}}
    kwargs = make_study(tmp_path, n_windows=10, ablations=ablations)
    grid = kwargs["study"]
    assert grid.labels == {"gamma_half": "Half discount"}
    assert "label" not in grid.settings["gamma_half"] and grid.variants["gamma_half"].train.gamma == 0.5
    html = htmllib.unescape(report.render_report(**kwargs).html.read_text(encoding="utf-8"))
    assert "<code>gamma_half</code> = Half discount;" in html
    assert "<h3>Half discount <small>(<code>gamma_half</code>: gamma = 0.5)</small></h3>" in html
    assert report.label("gamma_half") == "gamma_half"  # only while that study's report is drawn
    with pytest.raises(ValueError, match=r"ablations\.gamma_half\.label: expected a non-empty display name"):
        study.Study.from_config(study_config(ablations={**ablations, "gamma_half": {"label": " "}}))
    with pytest.raises(ValueError, match=r"base\.label"):
        study.Study.from_config(study_config(base={**load_config()["base"], "label": "x"}))


def test_the_page_says_what_each_deterministic_forecast_is(rendered):
    words = forecast_words(PredictConfig(timing="median", oversample=1000, cv_blend=0.5))
    assert words == ("at each step the geometric median of its 1000 policy rollouts, blended per step with constant "
                     "velocity at weight cv_blend = 0.5: (1 − 0.5) × that forecast + 0.5 × constant velocity")
    assert forecast_words(PredictConfig(timing="expected_moves")).startswith("the policy's expected path")
    _, out = rendered
    page = " ".join(htmllib.unescape(out.html.read_text(encoding="utf-8")).split())
    assert "Its deterministic forecast is at each step the geometric median of its 200 policy rollouts, blended" in page
    assert "Deterministic forecast: the policy's expected path" in page


def test_the_page_shows_where_methods_win_and_lose_on_the_benchmark_subset(rendered, tmp_path):
    kwargs, out = rendered
    table = pd.read_csv(out.tables["conditions"])
    assert set(table["factor"]) == {"density", "speed", "speed_change"}
    assert set(table["split"]) == {"eth", "hotel", "scenario5", "all"}  # eth_ucy's two splits pooled
    # Every method is binned on the same windows: a bin has one window count whatever the method.
    assert table.groupby(["dataset", "split", "factor", "bin"])["n_windows"].nunique().eq(1).all()
    pooled = table[(table.split == "all") & (table.factor == "speed")]
    # eth's and hotel's 30 test windows per seed (each seed's draw has its own window ids here).
    assert pooled.groupby("method")["n_windows"].sum().eq(2 * 30 * len(SEEDS)).all()
    html = htmllib.unescape(out.html.read_text(encoding="utf-8"))
    assert '<h2 id="conditions">Where methods win and lose</h2>' in html and "eth_ucy, speed change" in html
    assert out.figures["conditions"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Without the cells' windows the section says it did not run, and the files still exist.
    bare = report.render_report(**{**kwargs, "draws": None, "out_html": tmp_path / "r.html", "assets_dir": tmp_path / "a"})
    assert "Not run: the breakdown reads the test windows" in bare.html.read_text(encoding="utf-8")
    assert pd.read_csv(bare.tables["conditions"]).empty and bare.figures["conditions"].is_file()


def test_a_study_without_the_paper_s_variants_ranks_none_of_them():
    # A study of the extension and baselines only: the reproduction section lists no ranking of the
    # paper's variants for it (it raised IndexError).
    from medirl.report.page import _reproduction
    ranking = pd.DataFrame([{"dataset": "eth_ucy", "split": "mean", "subset": "benchmark", "kind": kind,
                             "rank": pd.NA, "method": method, "ade": ade}
                            for kind, method, ade in [("baseline", "cv", 0.52), ("extension", "extended", 0.48)]])
    repro = pd.DataFrame(columns=["dataset", "n_splits", "method", "ade", "fde", "nl_ade", "nl_fraction", "accuracy"])
    assert _reproduction(repro, ranking)["our_rank"] == {}
    ranking.loc[len(ranking)] = {"dataset": "eth_ucy", "split": "mean", "subset": "benchmark", "kind": "variant",
                                 "rank": 1, "method": "original", "ade": 0.6}
    assert _reproduction(repro, ranking)["our_rank"] == {"eth_ucy": "Original"}


def test_figures_drawn_in_two_processes_are_the_same_files(rendered, tmp_path):
    kwargs, out = rendered
    again = report.render_report(**{**kwargs, "out_html": tmp_path / "report.html", "assets_dir": tmp_path / "assets",
                                    "workers": 2})
    assert set(again.figures) == set(out.figures)
    for name, path in out.figures.items():
        assert again.figures[name].read_bytes() == path.read_bytes(), name
    page = again.html.read_text(encoding="utf-8").replace(str(tmp_path / "assets"), str(kwargs["assets_dir"]))
    assert page == out.html.read_text(encoding="utf-8")  # the same page but for where its files lie
