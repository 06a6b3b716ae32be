"""The report's parts of the extension (entries that extend another) and the fitted cv_blend weights."""

from __future__ import annotations

import html as htmllib
import re

import numpy as np
import pandas as pd
import pytest

from medirl import aggregate, report
from medirl.report.markdown import fitted_markdown, main, parts_markdown
from medirl.report.page import fitted_sentence
from medirl.report.tables import PART_METRICS, detectable_effect
from test_report import FITTED_WEIGHT, SEEDS, VARIANTS, load_config, make_study

#: Two entries that each change one part of ``extended``: the tiny study's ADE of the first is shifted
#: like every unnamed method (0.05 m, so well above extended's −0.2 m), the second like extended itself
#: (``test_report.SHIFT``).
PARTS = {"extended_no_mirror": {"extends": "extended", "mirror": False},
         "extended_no_blend": {"extends": "extended", "cv_blend": 0.0, "label": "Extended without the CV blend"}}


@pytest.fixture(scope="module")
def with_parts(tmp_path_factory):
    """The tiny study of ``test_report`` with :data:`PARTS` beside its variants, rendered."""
    ablations = {**{v: load_config()["ablations"][v] for v in VARIANTS}, **PARTS}
    kwargs = make_study(tmp_path_factory.mktemp("parts"), n_windows=12, ablations=ablations)
    out = report.render_report(**kwargs)
    return kwargs, out, htmllib.unescape(out.html.read_text(encoding="utf-8"))


def test_the_section_lists_each_entry_that_extends_another_with_what_it_changes(with_parts):
    kwargs, out, html = with_parts
    assert kwargs["study"].parents == {"extended_no_mirror": "extended", "extended_no_blend": "extended"}
    assert '<h2 id="parts">What the extension\'s parts do</h2>' in html and 'href="#parts"' in html
    assert ("<h3>extended_no_mirror <small>(<code>extended_no_mirror</code>: <code>extended</code> with mirror: false)"
            "</small></h3>") in html
    assert "<code>extended</code> with cv_blend: 0.0" in html  # its own change, not extended's whole entry
    parts = pd.read_csv(out.tables["parts"])
    assert set(parts["variant"]) == set(PARTS) and set(parts["parent"]) == {"extended"}
    assert set(parts["metric"]) == set(PART_METRICS) == {"ade", "fde", "ade_best20", "kde_nll"}
    # Ablations of the extension are extensions: never ranked with the paper's variants.
    ranking = pd.read_csv(out.tables["ranking"])
    assert set(ranking[ranking["method"].isin(list(PARTS))]["kind"]) == {"extension"}


def test_the_section_s_numbers_are_the_paired_differences_by_hand(with_parts):
    kwargs, out, _ = with_parts
    parts = pd.read_csv(out.tables["parts"])
    per_window = aggregate.load_per_window(kwargs["eval_files"])
    headline = parts["subset"].iloc[0]
    assert headline == "full"  # the headline subset, as the hypotheses
    for variant in PARTS:
        for metric in PART_METRICS:
            for split in ("eth", "hotel", "scenario5"):
                cell = per_window[(per_window["split"] == split) & (per_window["subset"] == headline)]
                wide = cell.pivot_table(index=["seed", "window_id"], columns="method", values=metric)
                # Same windows, same seeds: the mean over seeds of each seed's mean window difference.
                by_hand = (wide[variant] - wide["extended"]).groupby(level="seed").mean().mean()
                row = parts[(parts["variant"] == variant) & (parts["metric"] == metric)
                            & (parts["split"] == split)].iloc[0]
                assert row["diff"] == pytest.approx(by_hand, rel=1e-5, abs=1e-9), (variant, metric, split)
                assert row["diff_lo"] <= row["diff"] <= row["diff_hi"]
                half, mde = detectable_effect(row["diff_lo"], row["diff_hi"], kwargs["study"].stats.ci_level)
                assert row["ci_half_width"] == pytest.approx(half, rel=1e-4)
                assert row["mde80"] == pytest.approx(mde, rel=1e-4)
                expected = ("lower" if row["diff_hi"] < 0 else "higher" if row["diff_lo"] > 0
                            else "identical" if row["diff_lo"] == row["diff_hi"] == 0 else "inconclusive")
                assert row["reading"] == expected
    ade = parts[parts["metric"] == "ade"].set_index(["variant", "split"])["reading"]
    assert set(ade["extended_no_mirror"]) == {"higher"}  # 0.25 m above extended everywhere
    assert "inconclusive" in set(ade["extended_no_blend"])  # shifted as extended is


def test_the_section_is_absent_without_such_entries(tmp_path):
    kwargs = make_study(tmp_path, n_windows=10)
    assert kwargs["study"].parents == {}
    out = report.render_report(**kwargs)
    html = out.html.read_text(encoding="utf-8")
    assert 'id="parts"' not in html and 'href="#parts"' not in html
    parts = pd.read_csv(out.tables["parts"])
    assert parts.empty and "reading" in parts.columns  # the registered file exists after any run


def test_an_entry_whose_parent_was_not_paired_reads_no_reference(with_parts):
    from medirl.report.tables import parts_table

    kwargs, _, _ = with_parts
    summary = pd.read_csv(kwargs["summary_csv"])
    unpaired = summary.drop(columns=[c for c in summary.columns if c.startswith("vs_extended_")])
    table = parts_table(unpaired, "full", {"extended_no_mirror": "extended"}, {}, ["extended_no_mirror"], {}, 0.95)
    assert set(table["reading"]) == {"no reference"} and table["diff"].isna().all()
    missing = parts_table(summary, "full", {"extended_no_mirror": "extended"}, {}, [], {}, 0.95)
    assert missing.empty  # an entry that did not run has no rows


def test_each_run_s_fitted_weight_is_shown_beside_its_rows_and_datasets_that_differ_are_named(with_parts):
    kwargs, out, html = with_parts
    fitted = pd.read_csv(out.tables["fitted_blend"])
    # extended and extended_no_mirror fit (cv_blend: fit); extended_no_blend has cv_blend 0 and fits nothing.
    assert set(fitted["method"]) == {"extended", "extended_no_mirror"}
    for r in fitted.to_dict("records"):
        assert r["cv_blend"] == pytest.approx(FITTED_WEIGHT[r["split"]] + 0.05 * r["seed"])
    assert len(fitted) == 2 * 2 * 3 * len(SEEDS)  # methods x subsets x splits x seeds
    page = " ".join(html.split())
    assert "<td class=\"l\">0.4, 0.45 (seeds 0, 1)</td></tr>" in page  # extended's eth row of its ADE table
    assert ("Fitted cv_blend, subset full: The fitted weight differs between datasets: eth_ucy 0.4–0.55 (median "
            "0.475); thor_magni 0.2–0.25 (median 0.225).") in page
    assert "cv_blend = fit: of w = 0, 0.05, …, 1, the one with the lowest validation ADE" in page


def test_each_run_s_network_of_the_deterministic_forecast_is_shown_beside_its_fitted_weight(tmp_path):
    # The shipped extended names extended_king_moves (deterministic_from); the tiny study's records
    # (test_report.chosen) take its network on hotel seed 1 only. The shipped extended_king_moves extends
    # extended_no_choice, not run here: here it extends extended, choosing nothing as that entry does.
    shipped = load_config()["ablations"]
    king_moves = {**shipped["extended_king_moves"], "extends": "extended", "deterministic_from": []}
    ablations = {**{v: shipped[v] for v in VARIANTS}, "extended_king_moves": king_moves}
    kwargs = make_study(tmp_path, n_windows=10, ablations=ablations)
    out = report.render_report(**kwargs)
    fitted = pd.read_csv(out.tables["fitted_blend"])
    mine = fitted[fitted["method"] == "extended"]
    picked = mine[mine["deterministic_network"] == "extended_king_moves"]
    assert set(zip(picked["split"], picked["seed"])) == {("hotel", 1)}
    assert set(mine["deterministic_network"]) == {"extended", "extended_king_moves"}
    assert fitted[fitted["method"] == "extended_king_moves"]["deterministic_network"].isna().all()
    page = " ".join(htmllib.unescape(out.html.read_text(encoding="utf-8")).split())
    assert '<td class="l">own (seed 0); extended_king_moves (seed 1)</td></tr>' in page  # hotel's row
    assert ("The deterministic forecast came from extended_king_moves's network in 1 of 6 runs, chosen on their "
            "validation windows (eth_ucy/hotel).") in page  # in each subset (full, seed_scale)
    table = fitted_markdown(fitted)
    assert re.search(r"\| extended \| full \| eth_ucy/hotel \| 0\.5, 0\.55 \|.*\| own, extended_king_moves \|", table)


def test_the_fitted_sentence_says_one_weight_a_spread_or_a_difference_between_datasets():
    def table(rows):
        return pd.DataFrame(rows, columns=["dataset", "cv_blend"])

    assert fitted_sentence(table([("a", 0.5), ("b", 0.5)])) == "Every run fitted w = 0.5."
    assert fitted_sentence(table([("a", 0.5), ("a", 0.6), ("b", 0.6), ("b", 0.5)])) == (
        "The fitted weight varies between runs: a 0.5–0.6 (median 0.55); b 0.5–0.6 (median 0.55).")
    assert fitted_sentence(table([("a", 0.5), ("b", 0.3)])) == (
        "The fitted weight differs between datasets: a 0.5; b 0.3.")


def test_markdown_prints_the_parts_and_the_fitted_weights(with_parts, tmp_path, capsys):
    kwargs, out, _ = with_parts
    parts = pd.read_csv(out.tables["parts"], keep_default_na=False, na_values=[""])
    tables = dict(parts_markdown(parts))
    ade = tables["What the extension's parts do: ADE (m), subset full"]
    row = parts[(parts["variant"] == "extended_no_mirror") & (parts["metric"] == "ade") & (parts["split"] == "eth")]
    r = row.iloc[0]
    assert (f"higher: {r['diff']:+.3f} [{r['diff_lo']:+.3f}, {r['diff_hi']:+.3f}], detectable {r['mde80']:.3f}"
            in ade)
    assert ade.splitlines()[0] == "| entry − the entry it extends | eth_ucy/eth | eth_ucy/hotel | thor_magni/scenario5 |"
    assert "| extended_no_mirror (extended with mirror: false) |" in ade
    fitted = fitted_markdown(pd.read_csv(out.tables["fitted_blend"]))
    assert "| extended | full | eth_ucy/eth | 0.4, 0.45 | 0.300 | 0.725 |" in fitted
    # The command prints both where the report wrote them, and neither where it did not.
    splits = tmp_path / "splits.csv"
    aggregate.split_table(pd.read_csv(kwargs["metrics_csv"]), splits)
    assert main(["--splits", str(splits), "--hypotheses", "none", "--conditions", "none",
                 "--parts", str(out.tables["parts"]), "--fitted", str(out.tables["fitted_blend"])]) == 0
    printed = capsys.readouterr().out
    assert "### What the extension's parts do: KDE-NLL (nats), subset full" in printed
    assert "### cv_blend fitted on each run's validation windows" in printed
    assert main(["--splits", str(splits), "--hypotheses", "none", "--conditions", "none", "--parts", "none",
                 "--fitted", "none"]) == 0
    assert "extension's parts" not in capsys.readouterr().out
    assert np.isfinite(parts["diff"]).all()


def test_an_entry_whose_every_paired_difference_is_zero_reads_identical(with_parts):
    """A part that does not act on a metric (K-means on the deterministic forecast) is not 'inconclusive'."""
    from medirl.report.tables import parts_table

    kwargs, _, _ = with_parts
    summary = pd.read_csv(kwargs["summary_csv"])
    same = summary["method"] == "extended_no_blend"
    for column in ("vs_extended_diff", "vs_extended_diff_lo", "vs_extended_diff_hi"):
        summary.loc[same, column] = 0.0
    table = parts_table(summary, "full", {"extended_no_blend": "extended"}, {}, ["extended_no_blend"], {}, 0.95)
    assert set(table["reading"]) == {"identical"}
