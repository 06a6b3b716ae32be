"""The self-contained HTML report that mirrors the replication paper's Results section.

:func:`render_report` reads the study tables (``metrics.csv``, ``summary.csv`` from
:mod:`medirl.stats`), the per-window error files (for distributions) and the
training histories, draws the figures with seaborn/matplotlib (Agg backend), writes
every figure as a PNG and every derived table as a CSV next to the report (for
Snakemake's ``report()``), and renders ``report/report.html.j2`` into one HTML file
whose figures are base64 ``data:`` URIs and whose CSS is inline, so it opens
offline. Every number printed comes from ``metrics.csv``/``summary.csv`` or from a
derived table written here (ranking, benchmark, hypotheses, reproduction, run
times); published numbers are constants below, labelled with their source.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import math
import os
import platform
import subprocess
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless rendering inside Snakemake jobs; must precede pyplot

import jinja2  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
import yaml  # noqa: E402

from medirl.configuration import check, parse_config  # noqa: E402
from medirl import stats  # noqa: E402

BASELINES = ("cv", "linear")
REFERENCE = "original"
ANCHOR = "cv"

#: Display names; the paper's wording for its variants, the name itself for new ablations.
LABELS = {
    "original": "Original",
    "no_hidden_layer": "Removed Hidden Layer",
    "no_state_dim": "Removed State Dimension",
    "no_discount": "Removed Discount Factor",
    "leaky_relu": "Leaky ReLU instead of ReLU",
    "mse_loss": "Mean Squared Error instead of Max Entropy",
    "cv": "Constant velocity",
    "linear": "Linear extrapolation",
}


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of Gupta & Gunukula (2024), judged on the ADE difference to ``original``."""

    variant: str
    """Ablation variant the hypothesis is about."""
    statement: str
    """The hypothesis in the paper's words (paraphrased)."""
    expected: str
    """Predicted sign of ADE(variant) - ADE(original): 'lower' or 'higher'."""


HYPOTHESES = (
    Hypothesis("no_hidden_layer", "Removing the 2048-unit hidden layer makes the model far less accurate.", "higher"),
    Hypothesis("no_state_dim", "Removing the height z from the state (3-D to 2-D) improves accuracy.", "lower"),
    Hypothesis("no_discount", "Removing the discount factor makes the model operate worse.", "higher"),
    Hypothesis("leaky_relu", "Leaky ReLU makes the activation more robust and the model better.", "lower"),
    Hypothesis("mse_loss", "Replacing the MaxEnt objective by mean squared error makes the model worse.", "higher"),
)

#: Fahad, Chen & Guo (IROS 2018): their own data and code (accuracy in %, rest in m).
FAHAD_2018 = {"accuracy": 96.6, "ade": 0.40, "fde": 0.81, "nl_ade": 0.41}
#: Gupta & Gunukula (2024) ADE in m: other data, and code that was not MEDIRL.
REPLICATION_2024 = {
    "original": 1.12, "no_hidden_layer": 1.14, "no_state_dim": 0.91,
    "no_discount": 1.13, "leaky_relu": 1.15, "mse_loss": 1.15,
}
REPLICATION_2024_RANKING = ("no_state_dim", "original", "no_discount", "no_hidden_layer", "mse_loss", "leaky_relu")
#: ETH/UCY mean over the five splits (ADE, FDE in m), reported by others.
PUBLISHED_ETH_UCY = (
    ("Linear", "0.79", "1.59", "Gupta et al., Social GAN, CVPR 2018, Table 1"),
    ("Social-LSTM", "0.72", "1.54", "Alahi et al., CVPR 2016, as reported by Gupta et al. 2018"),
    ("Social-GAN (SGAN-20VP-20), best-of-20", "0.61", "1.21", "Gupta et al., Social GAN, CVPR 2018"),
    ("Trajectron++, best-of-20, after the velocity-leak fix", "≈0.32", "≈0.55",
     "Salzmann et al., ECCV 2020 (arXiv:2001.03093), corrected code release"),
)
#: Constant velocity under the exact Social-GAN window protocol on the shared files
#: (ADE, FDE); a faithful loader reproduces them to +-0.001 m.
CV_PROTOCOL = {
    "eth": (0.995, 2.234), "hotel": (0.323, 0.617), "univ": (0.524, 1.165),
    "zara1": (0.431, 0.960), "zara2": (0.326, 0.728), "mean": (0.520, 1.141),
}
ETH_UCY_SPLITS = ("eth", "hotel", "univ", "zara1", "zara2")

DEFAULT_TEMPLATE = Path(__file__).resolve().parents[2] / "report" / "report.html.j2"


@dataclass(frozen=True)
class ReportConfig:
    """Settings of the HTML report (config key ``report``)."""

    headline_subset: str | None = None
    """Subset drawn in the figures; None = the subset with the most test windows (ties: config order)."""
    benchmark_subset: str = "full"
    """Subset of the ETH/UCY benchmark table (the benchmark is defined on every test window)."""
    benchmark_dataset: str = "eth_ucy"
    """Dataset name of the ETH/UCY leave-one-scene-out benchmark."""
    dpi: int = 80
    """Resolution of the PNG figures."""

    def __post_init__(self) -> None:
        check(30 <= self.dpi <= 300, "dpi", f"must lie in [30, 300], got {self.dpi}")

    @classmethod
    def from_dict(cls, d: Mapping | None, where: str = "report") -> "ReportConfig":
        """Build from a config mapping; unknown keys or bad values raise ValueError naming ``where.key``."""
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class ReportArtifacts:
    """What :func:`render_report` wrote."""

    html: Path
    """The self-contained report."""
    figures: dict[str, Path]
    """Figure name -> PNG file (the same images are embedded in the HTML)."""
    tables: dict[str, Path]
    """Derived table name -> CSV file."""


# ------------------------------------------------------------------------ inputs


def label(method: str) -> str:
    """Display name of a method."""
    return LABELS.get(method, method)


def variant_order(config: Mapping) -> list[str]:
    """Variants in config order with ``original`` first (study config key ``ablations``)."""
    ablations = config.get("ablations")
    if not isinstance(ablations, Mapping) or not ablations:
        raise ValueError("config.ablations: expected a non-empty mapping of variant name -> overrides")
    names = list(ablations)
    return ([REFERENCE] if REFERENCE in names else []) + [n for n in names if n != REFERENCE]


def load_histories(loss_files: Iterable[str | os.PathLike]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training histories and run metadata.

    ``loss_files`` are ``.../{dataset}/{split}/{subset}/{variant}/seed{seed}/losses.csv``
    (columns ``epoch, train_loss, val_loss``) with ``model.json`` beside each (key
    ``train_seconds``). Returns (per-epoch long frame, one row per run with
    ``epochs`` and ``train_seconds``).
    """
    curves, runs = [], []
    for path in map(Path, loss_files):
        parts = path.parts
        if len(parts) < 6 or path.name != "losses.csv" or not parts[-2].startswith("seed") or not parts[-2][4:].isdigit():
            raise ValueError(f"{path}: not a '.../{{dataset}}/{{split}}/{{subset}}/{{variant}}/seed{{N}}/losses.csv' path")
        key = dict(zip(("dataset", "split", "subset", "method"), parts[-6:-2]), seed=int(parts[-2][4:]))
        df = pd.read_csv(path)
        if list(df.columns) != ["epoch", "train_loss", "val_loss"] or df.empty:
            raise ValueError(f"{path}: expected columns epoch,train_loss,val_loss and at least one row")
        meta_path = path.with_name("model.json")
        try:
            meta = json.loads(meta_path.read_text())
            seconds = float(meta["train_seconds"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{meta_path}: needs a numeric 'train_seconds' ({exc!r})") from None
        curves.append(df.assign(**key))
        runs.append({**key, "epochs": int(df["epoch"].max()), "train_seconds": seconds})
    hist = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(
        columns=["epoch", "train_loss", "val_loss", "dataset", "split", "subset", "method", "seed"])
    return hist, pd.DataFrame(runs, columns=["dataset", "split", "subset", "method", "seed", "epochs", "train_seconds"])


def _not_applicable(entries: Iterable) -> dict[tuple[str, str], str]:
    """(dataset, variant) -> reason, from dicts {dataset, variant, reason} or (dataset, variant[, reason]) tuples."""
    out = {}
    for i, e in enumerate(entries):
        if isinstance(e, Mapping):
            if "dataset" not in e or "variant" not in e:
                raise ValueError(f"not_applicable[{i}]: needs keys 'dataset' and 'variant', got {sorted(e)}")
            out[(e["dataset"], e["variant"])] = e.get("reason", "not applicable to this dataset")
        else:
            e = tuple(e)
            if len(e) not in (2, 3):
                raise ValueError(f"not_applicable[{i}]: expected (dataset, variant[, reason]), got {e!r}")
            out[(e[0], e[1])] = e[2] if len(e) == 3 else "not applicable to this dataset"
    return out


# ------------------------------------------------------------------ derived tables


def _panels(summary: pd.DataFrame) -> list[tuple[str, str]]:
    """(dataset, split) panels in a stable order: datasets sorted, ETH/UCY splits in benchmark order."""
    pairs = summary[["dataset", "split"]].drop_duplicates().itertuples(index=False)
    rank = {s: i for i, s in enumerate(ETH_UCY_SPLITS)}
    return sorted(((d, s) for d, s in pairs), key=lambda p: (p[0], rank.get(p[1], len(rank)), p[1]))


def ranking_table(summary: pd.DataFrame, subset: str, variants: Sequence[str]) -> pd.DataFrame:
    """Variants ranked by mean ADE, lowest first, per (dataset, split) and per dataset.

    A dataset-level row ("mean" split) averages the split means and ranks only variants
    run on every split of that dataset. Baselines are ranked alongside (``kind``
    column) so the sentence can place constant velocity, but not counted in ``rank``.
    """
    ade = summary[(summary["subset"] == subset) & (summary["metric"] == "ade")]
    rows = []
    for dataset, block in ade.groupby("dataset", sort=True):
        splits = sorted(block["split"].unique())
        groups = [(s, block[block["split"] == s]) for s in splits]
        if len(splits) > 1:
            wide = block.pivot(index="method", columns="split", values="mean").dropna()
            groups.append(("mean", wide.mean(axis=1).rename("mean").reset_index()))
        for split, g in groups:
            g = g[g["method"].isin(list(variants) + list(BASELINES))].sort_values(["mean", "method"])
            rank = 0
            for method, value in zip(g["method"], g["mean"]):
                kind = "baseline" if method in BASELINES else "variant"
                rank += kind == "variant"
                rows.append({"dataset": dataset, "split": split, "subset": subset, "kind": kind,
                             "rank": rank if kind == "variant" else pd.NA, "method": method, "ade": value})
    return pd.DataFrame(rows, columns=["dataset", "split", "subset", "kind", "rank", "method", "ade"])


def ranking_sentence(ranking: pd.DataFrame, dataset: str, split: str) -> str:
    """The paper's ranking sentence for one (dataset, split-or-'mean') from :func:`ranking_table`."""
    g = ranking[(ranking["dataset"] == dataset) & (ranking["split"] == split)]
    variants = g[g["kind"] == "variant"]
    text = "The ranking from lowest displacement to highest displacement is as follows: " + ", ".join(
        f"{label(m)} ({v:.3f} m)" for m, v in zip(variants["method"], variants["ade"])) + "."
    cv = g[g["method"] == ANCHOR]
    if not cv.empty:
        beaten = int((variants["ade"] < float(cv["ade"].iloc[0])).sum())
        text += (f" Constant velocity scores {float(cv['ade'].iloc[0]):.3f} m; "
                 f"{beaten} of {len(variants)} variant(s) have a lower mean ADE.")
    return text


def hypotheses_table(summary: pd.DataFrame, subset: str, variants: Sequence[str],
                     not_applicable: Mapping[tuple[str, str], str]) -> pd.DataFrame:
    """Verdict per (hypothesis, dataset, split) from the CI of ADE(variant) - ADE(original).

    held: the CI lies wholly on the predicted side of 0; did not hold: wholly on the
    other side; inconclusive: it includes 0. Also listed: not applicable, not run, and
    no reference (the variant ran but ``original`` did not, so there is nothing to pair with).
    """
    ade = summary[(summary["subset"] == subset) & (summary["metric"] == "ade")]
    rows = []
    for h in HYPOTHESES:
        for dataset, split in _panels(summary):
            base = {"variant": h.variant, "hypothesis": h.statement, "expected": h.expected,
                    "dataset": dataset, "split": split, "subset": subset}
            hit = ade[(ade["dataset"] == dataset) & (ade["split"] == split) & (ade["method"] == h.variant)]
            if (dataset, h.variant) in not_applicable:
                rows.append({**base, "verdict": "not applicable"})
            elif h.variant not in variants or hit.empty:
                rows.append({**base, "verdict": "not run"})
            else:
                r = hit.iloc[0]
                found = r[f"vs_{REFERENCE}_direction"]
                verdict = ("inconclusive" if found == "inconclusive" else "held" if found == h.expected
                           else "did not hold" if found in ("lower", "higher") else "no reference")
                rows.append({**base, "diff": r[f"vs_{REFERENCE}_diff"], "diff_lo": r[f"vs_{REFERENCE}_diff_lo"],
                             "diff_hi": r[f"vs_{REFERENCE}_diff_hi"], "p_holm": r[f"vs_{REFERENCE}_p_holm"],
                             "verdict": verdict})
    return pd.DataFrame(rows, columns=["variant", "hypothesis", "expected", "dataset", "split", "subset",
                                       "diff", "diff_lo", "diff_hi", "p_holm", "verdict"])


def benchmark_table(summary: pd.DataFrame, cfg: ReportConfig, variants: Sequence[str]) -> pd.DataFrame:
    """ETH/UCY ADE/FDE (and best-of-20) of this run per split and the mean over the five splits."""
    sel = summary[(summary["dataset"] == cfg.benchmark_dataset) & (summary["subset"] == cfg.benchmark_subset)]
    rows = []
    for method in list(BASELINES) + list(variants):
        for kind, (m_ade, m_fde) in (("", ("ade", "fde")), ("best-of-20", ("ade_best20", "fde_best20"))):
            row = {"method": method, "forecast": kind or "deterministic"}
            values = []
            for split in ETH_UCY_SPLITS:
                a = sel[(sel["split"] == split) & (sel["method"] == method) & (sel["metric"] == m_ade)]["mean"]
                f = sel[(sel["split"] == split) & (sel["method"] == method) & (sel["metric"] == m_fde)]["mean"]
                a, f = (float(a.iloc[0]) if len(a) else math.nan), (float(f.iloc[0]) if len(f) else math.nan)
                row[f"{split}_ade"], row[f"{split}_fde"] = a, f
                values.append((a, f))
            # The benchmark mean is defined over all five splits; partial means are not shown.
            ok = all(np.isfinite(v).all() for v in values)
            row["mean_ade"] = float(np.mean([v[0] for v in values])) if ok else math.nan
            row["mean_fde"] = float(np.mean([v[1] for v in values])) if ok else math.nan
            if any(np.isfinite(v).any() for v in values):
                rows.append(row)
    cols = ["method", "forecast"] + [f"{s}_{m}" for s in ETH_UCY_SPLITS + ("mean",) for m in ("ade", "fde")]
    return pd.DataFrame(rows, columns=cols)


def reproduction_table(summary: pd.DataFrame, metrics: pd.DataFrame, subset: str,
                       variants: Sequence[str]) -> pd.DataFrame:
    """This run's ADE, FDE, NL-ADE (+flagged fraction) and accuracy per dataset, per variant.

    ADE/FDE are the summary means; NL-ADE, flagged fraction and accuracy are the seed
    means of metrics.csv. A dataset with several splits is averaged over its splits.
    """
    m = metrics[metrics["subset"] == subset].groupby(["dataset", "split", "method"])[
        ["nl_ade", "nl_fraction", "accuracy"]].mean().reset_index()
    s = summary[(summary["subset"] == subset) & summary["metric"].isin(["ade", "fde"])].pivot_table(
        index=["dataset", "split", "method"], columns="metric", values="mean").reset_index()
    both = s.merge(m, on=["dataset", "split", "method"], how="left")
    out = both.groupby(["dataset", "method"])[["ade", "fde", "nl_ade", "nl_fraction", "accuracy"]].mean()
    out["n_splits"] = both.groupby(["dataset", "method"])["split"].nunique()
    out = out.reset_index()
    out = out[out["method"].isin(list(variants) + list(BASELINES))]
    out["subset"] = subset
    return out[["dataset", "subset", "method", "n_splits", "ade", "fde", "nl_ade", "nl_fraction", "accuracy"]]


def run_time_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean epochs and training seconds over seeds per (dataset, split, subset, variant)."""
    if runs.empty:
        return pd.DataFrame(columns=["dataset", "split", "subset", "method", "n_seeds", "epochs", "train_seconds"])
    g = runs.groupby(["dataset", "split", "subset", "method"])
    return g.agg(n_seeds=("seed", "nunique"), epochs=("epochs", "mean"), train_seconds=("train_seconds", "mean")).reset_index()


# ------------------------------------------------------------------------ figures


def _palette(methods: Sequence[str]) -> dict[str, tuple]:
    """One fixed colour per method across all figures (baselines in greys)."""
    colours = sns.color_palette("tab10", n_colors=max(10, len(methods)))
    out, i = {}, 0
    for m in methods:
        if m in BASELINES:
            out[m] = (0.35, 0.35, 0.35) if m == ANCHOR else (0.65, 0.65, 0.65)
        else:
            out[m] = colours[i % len(colours)]
            i += 1
    return out


def _grid(n: int, height: float = 2.6, right: float = 0.98):
    """A grid of n panels, three per row, with a fixed layout; returns (figure, axes[:n]).

    Fixed margins instead of tight_layout: tight_layout draws every figure an extra
    time, which was a third of the report's rendering time.
    """
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.8 * ncols, height * nrows + 0.6), squeeze=False)
    top = 1 - 0.55 / (height * nrows + 0.6)
    fig.subplots_adjust(left=0.07, right=right, bottom=0.45 / (height * nrows + 0.6) + 0.04, top=top - 0.04,
                        wspace=0.3, hspace=0.55)
    axes = axes.ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _na_panel(ax, title: str, reason: str) -> None:
    ax.set_title(title, fontsize=9)
    ax.text(0.5, 0.5, "not applicable\n" + textwrap.fill(reason, 36), ha="center", va="center", fontsize=8,
            transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


def _seed_band(h: pd.DataFrame, column: str) -> pd.DataFrame:
    """Per epoch: mean, min and max of ``column`` over the seeds that reached that epoch."""
    return h.groupby("epoch")[column].agg(["mean", "min", "max"]).reset_index()


def fig_variant_loss(hist: pd.DataFrame, variant: str, panels, not_applicable, colour) -> plt.Figure:
    """Epoch Training Loss of one variant: train and val loss per epoch, mean and range over seeds.

    The band is the range over seeds (min to max): with a handful of seeds an
    interval estimate per epoch would pretend more than the data hold.
    """
    fig, axes = _grid(len(panels))
    legend = True  # on the first panel that has data
    for ax, (dataset, split) in zip(axes, panels):
        title = f"{dataset}/{split}"
        if (dataset, variant) in not_applicable:
            _na_panel(ax, title, not_applicable[(dataset, variant)])
            continue
        h = hist[(hist["dataset"] == dataset) & (hist["split"] == split) & (hist["method"] == variant)]
        if h.empty:
            _na_panel(ax, title, "no training history")
            continue
        for column, style, name in (("train_loss", "-", "train"), ("val_loss", "--", "validation")):
            b = _seed_band(h, column)
            ax.plot(b["epoch"], b["mean"], style, color=colour, lw=1.4, label=name)
            ax.fill_between(b["epoch"], b["min"], b["max"], color=colour, alpha=0.2, lw=0)
        if legend:
            ax.legend(fontsize=7)
            legend = False
        n_seeds = h["seed"].nunique()
        ax.set_title(f"{title} ({n_seeds} seed{'s' if n_seeds != 1 else ''})", fontsize=9)
        ax.set_xlabel("epoch")
        ax.set_ylabel("loss")
    fig.suptitle(f"Epoch Training Loss: {label(variant)}", fontsize=11)
    return fig


def fig_variant_ade(per_window: pd.DataFrame, summary: pd.DataFrame, variant: str, subset: str, panels,
                    not_applicable, palette) -> plt.Figure:
    """Average Displacement of one variant: per-window ADE distribution beside constant velocity.

    Step histograms (density) over all seeds' windows; dashed lines and the panel
    titles give the means from summary.csv.
    """
    fig, axes = _grid(len(panels))
    legend = True  # on the first panel that has data
    ade = summary[(summary["subset"] == subset) & (summary["metric"] == "ade")]
    for ax, (dataset, split) in zip(axes, panels):
        title = f"{dataset}/{split}"
        if (dataset, variant) in not_applicable:
            _na_panel(ax, title, not_applicable[(dataset, variant)])
            continue
        pw = per_window[(per_window["dataset"] == dataset) & (per_window["split"] == split)]
        values = {m: pw.loc[pw["method"] == m, "ade"].to_numpy() for m in (variant, ANCHOR)}
        values = {m: v for m, v in values.items() if v.size}
        if variant not in values:
            _na_panel(ax, title, "no evaluation")
            continue
        # Clip the long right tail at the 99th percentile so the bulk stays readable.
        hi = float(np.quantile(np.concatenate(list(values.values())), 0.99))
        edges = np.linspace(0.0, hi, 41)
        for m, v in values.items():
            density, _ = np.histogram(np.minimum(v, hi), bins=edges, density=True)
            ax.stairs(density, edges, color=palette[m], fill=m == variant, alpha=0.35 if m == variant else 1.0,
                      lw=1.2, label=m)
        parts = []
        for m in values:
            r = ade[(ade["dataset"] == dataset) & (ade["split"] == split) & (ade["method"] == m)]
            if not r.empty:
                ax.axvline(float(r["mean"].iloc[0]), color=palette[m], ls="--", lw=1)
                parts.append(f"{'cv ' if m == ANCHOR else ''}{float(r['mean'].iloc[0]):.3f} m")
        if legend:
            ax.legend(fontsize=7)
            legend = False
        ax.set_title(f"{title}: " + " | ".join(parts), fontsize=9)
        ax.set_xlabel("ADE per window (m)")
        ax.set_ylabel("density")
    fig.suptitle(f"Average Displacement: {label(variant)} vs constant velocity ({subset})", fontsize=11)
    return fig


def fig_all_losses(hist: pd.DataFrame, variants: Sequence[str], panels, palette) -> plt.Figure:
    """All variants' training curves: train loss / its first-epoch value, mean over seeds.

    Normalised because the MaxEnt negative log-likelihood and the MSE objective have
    different units; the ratio shows how far each variant's training went.
    """
    fig, axes = _grid(len(panels), right=0.84)
    for ax, (dataset, split) in zip(axes, panels):
        h = hist[(hist["dataset"] == dataset) & (hist["split"] == split) & hist["method"].isin(variants)]
        ax.set_title(f"{dataset}/{split}", fontsize=9)
        ax.set_xlabel("epoch")
        ax.set_ylabel("train loss / epoch-1 loss")
        for v in variants:
            hv = h[h["method"] == v]
            if hv.empty:
                continue
            first = hv.loc[hv.groupby("seed")["epoch"].idxmin()].set_index("seed")["train_loss"].abs()
            rel = hv["train_loss"].to_numpy() / first.replace(0, 1.0).loc[hv["seed"]].to_numpy()
            b = _seed_band(hv.assign(relative=rel), "relative")
            ax.plot(b["epoch"], b["mean"], color=palette[v], lw=1.3)
    # One legend for the figure: panels can lack variants (not applicable there).
    handles = [Line2D([], [], color=palette[v], label=v) for v in variants]
    fig.suptitle("Training curves of all variants", fontsize=11)
    fig.legend(handles=handles, loc="center right", fontsize=8, title="variant")
    return fig


def fig_differences(summary: pd.DataFrame, subset: str, reference: str, methods: Sequence[str], panels,
                    palette, ci_level: float) -> plt.Figure:
    """ADE(method) - ADE(reference) with its hierarchical-bootstrap CI, per panel (forest plot)."""
    fig, axes = _grid(len(panels), height=0.35 * len(methods) + 1.2)
    fig.subplots_adjust(left=0.12, wspace=0.5)  # room for the method names
    ade = summary[(summary["subset"] == subset) & (summary["metric"] == "ade")]
    col = f"vs_{reference}_diff"
    for ax, (dataset, split) in zip(axes, panels):
        g = ade[(ade["dataset"] == dataset) & (ade["split"] == split)].set_index("method")
        shown = [m for m in methods if m != reference and m in g.index and col in g and np.isfinite(g.loc[m, col])]
        ax.axvline(0, color="black", lw=0.8)
        for i, m in enumerate(shown):
            d, lo, hi = g.loc[m, [col, col + "_lo", col + "_hi"]].astype(float)
            ax.errorbar(d, i, xerr=[[d - lo], [hi - d]], fmt="o", color=palette[m], capsize=3)
        ax.set_yticks(range(len(shown)), [m for m in shown], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(f"{dataset}/{split}", fontsize=9)
        ax.set_xlabel(f"ADE difference to {reference} (m)")
    fig.suptitle(f"Paired ADE difference to {label(reference)} ({subset}; {ci_level:.0%} CI)", fontsize=11)
    return fig


def _png(fig: plt.Figure, path: Path, dpi: int) -> str:
    """Write the figure to ``path`` and return it as a base64 data URI."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    data = buf.getvalue()
    path.write_bytes(data)
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


# -------------------------------------------------------------------- provenance


def collect_provenance(config: Mapping, repo_dir: str | os.PathLike = ".",
                       checksum_files: Iterable[str | os.PathLike] = (),
                       benchmark_files: Iterable[str | os.PathLike] = ()) -> dict:
    """Everything the provenance section prints, as a JSON-able dict.

    ``checksum_files`` are ``sha256sum``-format files ("<hex>  <path>" per line);
    ``benchmark_files`` are Snakemake ``benchmark:`` TSVs (columns ``s``, ``max_rss``...).
    The git commit is read with ``git rev-parse`` (read-only); without git it says so.
    """
    def git(*args: str) -> str | None:
        try:
            return subprocess.run(["git", "-C", str(repo_dir), *args], check=True, capture_output=True,
                                  text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    packages = {}
    for name in ("medirl", "snakemake", "torch", "numpy", "pandas", "scipy", "matplotlib", "seaborn",
                 "jinja2", "pyyaml"):
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = "not installed"
    checksums = {}
    for f in checksum_files:
        for n, line in enumerate(Path(f).read_text().splitlines(), 1):
            if not line.strip():
                continue
            digest, _, name = line.strip().partition("  ")
            if len(digest) != 64 or not name:
                raise ValueError(f"{f}, line {n}: expected '<sha256>  <path>'")
            checksums[name.lstrip("*")] = digest
    run_times = []
    for f in benchmark_files:
        b = pd.read_csv(f, sep="\t")
        if "s" not in b.columns:
            raise ValueError(f"{f}: not a Snakemake benchmark file (no 's' column)")
        run_times.append({"job": str(Path(f).with_suffix("")), "seconds": float(b["s"].mean()),
                          "max_rss_mb": float(pd.to_numeric(b.get("max_rss"), errors="coerce").mean())
                          if "max_rss" in b else math.nan})
    status = git("status", "--porcelain")
    return {
        "git_commit": git("rev-parse", "HEAD") or "not a git checkout",
        "git_dirty": bool(status) if status is not None else None,
        "packages": packages,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count()},
        "data_checksums": checksums,
        "run_times": run_times,
        "config_sha256": hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


# ------------------------------------------------------------------------- render


def _fmt(value, digits: int = 3) -> str:
    """Number for the page; NaN/None become an em dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)) or value is pd.NA:
        return "—"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return f"{float(value):.{digits}f}"


def _fmt_p(p) -> str:
    """p-value: three significant digits, '< 1e-300' style below float range."""
    if p is None or p is pd.NA or not math.isfinite(float(p)):
        return "—"
    p = float(p)
    return "< 1e-300" if p == 0 else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


def _ci(mean, lo, hi, digits: int = 3) -> str:
    if not all(isinstance(v, (int, float, np.floating)) and math.isfinite(float(v)) for v in (mean, lo, hi)):
        return "—"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _stats_rows(summary: pd.DataFrame, subset: str, metric: str, methods: Sequence[str], panels,
                not_applicable) -> list[dict]:
    """Rows of the statistics table for one subset and metric (n/a variants included)."""
    sel = summary[(summary["subset"] == subset) & (summary["metric"] == metric)]
    rows = []
    for dataset, split in panels:
        g = sel[(sel["dataset"] == dataset) & (sel["split"] == split)].set_index("method")
        for m in methods:
            base = {"panel": f"{dataset}/{split}", "method": m, "label": label(m)}
            if (dataset, m) in not_applicable:
                rows.append({**base, "na": not_applicable[(dataset, m)]})
                continue
            if m not in g.index or not math.isfinite(float(g.loc[m, "mean"])):
                continue
            r = g.loc[m]
            row = {**base, "na": None, "n_seeds": int(r["n_seeds"]), "n_windows": int(r["n_windows"]),
                   "mean": _ci(r["mean"], r["ci_lo"], r["ci_hi"])}
            for ref in (REFERENCE, ANCHOR):
                p = f"vs_{ref}_"
                if p + "diff" not in r.index:
                    row[ref] = None
                    continue
                row[ref] = {"diff": _ci(r[p + "diff"], r[p + "diff_lo"], r[p + "diff_hi"]),
                            "p": _fmt_p(r[p + "p_wilcoxon"]), "p_perm": _fmt_p(r[p + "p_perm"]),
                            "p_holm": _fmt_p(r[p + "p_holm"]), "dz": _fmt(r[p + "dz"], 2),
                            "rbc": _fmt(r[p + "rank_biserial"], 2),
                            "direction": r[p + "direction"] if isinstance(r[p + "direction"], str) else "—"}
            rows.append(row)
    return rows


def _records(df: pd.DataFrame) -> list[dict]:
    return df.to_dict("records")


def render_report(
    *,
    metrics_csv: str | os.PathLike,
    summary_csv: str | os.PathLike,
    eval_files: Sequence[str | os.PathLike],
    loss_files: Sequence[str | os.PathLike],
    config: Mapping,
    out_html: str | os.PathLike,
    assets_dir: str | os.PathLike,
    not_applicable: Iterable = (),
    provenance: Mapping | None = None,
    report_cfg: ReportConfig | None = None,
    template: str | os.PathLike = DEFAULT_TEMPLATE,
) -> ReportArtifacts:
    """Render the report; returns the HTML path and the PNG/CSV files written to ``assets_dir``.

    ``config`` is the study config (``ablations`` gives the variants and their order;
    the whole mapping is printed as YAML). ``not_applicable`` lists the (dataset,
    variant) pairs skipped, as dicts ``{dataset, variant, reason}`` or tuples.
    ``provenance`` is :func:`collect_provenance`'s dict (None = collected here
    without checksums or run times).
    """
    cfg = report_cfg or ReportConfig()
    # The level summary.csv was computed with (same config key the aggregate job read).
    ci_level = stats.StatsConfig.from_dict(config.get("stats"), where="stats").ci_level
    out_html, assets = Path(out_html), Path(assets_dir)
    assets.mkdir(parents=True, exist_ok=True)
    metrics = pd.read_csv(metrics_csv)
    summary = pd.read_csv(summary_csv)
    for name, df, need in (("metrics.csv", metrics, stats.KEYS), ("summary.csv", summary, stats.BLOCK + ("method", "metric", "mean"))):
        missing = sorted(set(need) - set(df.columns))
        if missing or df.empty:
            raise ValueError(f"{name}: empty or missing columns {missing}")
    na = _not_applicable(not_applicable)
    variants_cfg = variant_order(config)
    present = set(summary["method"])
    variants = [v for v in variants_cfg if v in present]
    methods = variants + [b for b in BASELINES if b in present]
    subsets = list(dict.fromkeys(s for s in (config.get("subsets") or {}) if s in set(summary["subset"])))
    subsets += sorted(set(summary["subset"]) - set(subsets))
    if cfg.headline_subset is None:
        # The most test windows make the most informative figures (full when it was run).
        size = summary.groupby("subset")["n_windows"].sum()
        headline = max(subsets, key=lambda x: (size.get(x, 0), -subsets.index(x)))
    else:
        headline = cfg.headline_subset
    if headline not in subsets:
        raise ValueError(f"report.headline_subset: {headline!r} was not run (subsets: {subsets})")
    panels = _panels(summary)

    # Distributions are drawn for the headline subset only: read just those files.
    per_window = stats.load_per_window([f for f in eval_files if stats.parse_eval_path(f)["subset"] == headline])
    hist, runs = load_histories(loss_files)
    hist_h = hist[hist["subset"] == headline]
    palette = _palette(methods)
    figures, uris = {}, {}

    def add(name: str, fig: plt.Figure) -> None:
        figures[name] = assets / f"{name}.png"
        uris[name] = _png(fig, figures[name], cfg.dpi)

    # seaborn's look, scoped to these figures (no global rcParams change for the caller).
    with plt.rc_context({**sns.axes_style("whitegrid"), **sns.plotting_context("paper")}):
        for v in variants:
            add(f"loss_{v}", fig_variant_loss(hist_h, v, panels, na, palette[v]))
            add(f"ade_{v}", fig_variant_ade(per_window, summary, v, headline, panels, na, palette))
        add("loss_all", fig_all_losses(hist_h, variants, panels, palette))
        for ref in (REFERENCE, ANCHOR):
            if ref in present:
                add(f"diff_vs_{ref}", fig_differences(summary, headline, ref, methods, panels, palette, ci_level))

    ranking = ranking_table(summary, headline, variants)
    hypotheses = hypotheses_table(summary, headline, variants, na)
    bench = benchmark_table(summary, cfg, variants)
    repro = reproduction_table(summary, metrics, headline, variants)
    times = run_time_table(runs)
    tables = {}
    for name, df in (("ranking", ranking), ("hypotheses", hypotheses), ("benchmark", bench),
                     ("reproduction", repro), ("run_times", times)):
        tables[name] = assets / f"{name}.csv"
        stats._write_csv(df, tables[name])

    # --- page context: strings only, formatted here so the template stays logic-free.
    ade_h = summary[(summary["subset"] == headline) & (summary["metric"] == "ade")]
    variant_sections = []
    for i, v in enumerate(variants):
        rows = []
        for dataset, split in panels:
            if (dataset, v) in na:
                rows.append({"panel": f"{dataset}/{split}", "na": na[(dataset, v)]})
                continue
            g = ade_h[(ade_h["dataset"] == dataset) & (ade_h["split"] == split)].set_index("method")
            if v not in g.index:
                continue
            r = g.loc[v]
            t = times[(times["dataset"] == dataset) & (times["split"] == split) & (times["subset"] == headline)
                      & (times["method"] == v)]
            rows.append({
                "panel": f"{dataset}/{split}", "na": None, "ade": _ci(r["mean"], r["ci_lo"], r["ci_hi"]),
                "cv": _fmt(g.loc[ANCHOR, "mean"]) if ANCHOR in g.index else "—",
                "vs_cv": _ci(r.get(f"vs_{ANCHOR}_diff"), r.get(f"vs_{ANCHOR}_diff_lo"), r.get(f"vs_{ANCHOR}_diff_hi")),
                "epochs": _fmt(float(t["epochs"].iloc[0]), 1) if len(t) else "—",
                "seconds": _fmt(float(t["train_seconds"].iloc[0]), 1) if len(t) else "—",
            })
        variant_sections.append({"name": v, "label": label(v), "overrides": config["ablations"].get(v) or {},
                                 "loss_fig": 2 * i + 1, "ade_fig": 2 * i + 2, "loss_uri": uris[f"loss_{v}"],
                                 "ade_uri": uris[f"ade_{v}"], "rows": rows})
    rankings = []
    for (dataset, split), _ in ranking.groupby(["dataset", "split"], sort=False):
        rankings.append({"where": f"{dataset} ({'mean over its splits' if split == 'mean' else split})",
                         "sentence": ranking_sentence(ranking, dataset, split), "headline": split == "mean"
                         or ranking[ranking["dataset"] == dataset]["split"].nunique() == 1})

    repro_rows = []
    for r in _records(repro):
        repro_rows.append({"dataset": r["dataset"], "n_splits": int(r["n_splits"]), "method": r["method"],
                           "label": label(r["method"]), "ade": _fmt(r["ade"]), "fde": _fmt(r["fde"]),
                           "nl_ade": _fmt(r["nl_ade"]), "nl_fraction": _fmt(100 * r["nl_fraction"], 1),
                           "accuracy": _fmt(100 * r["accuracy"], 1),
                           "replication": _fmt(REPLICATION_2024.get(r["method"]), 2)})
    our_rank = {}
    for dataset in sorted(ranking["dataset"].unique()):
        g = ranking[(ranking["dataset"] == dataset) & (ranking["kind"] == "variant")]
        split = "mean" if "mean" in set(g["split"]) else g["split"].iloc[0]
        our_rank[dataset] = ", ".join(label(m) for m in g[g["split"] == split]["method"])

    bench_rows = [{"label": label(r["method"]) + (" (best-of-20)" if r["forecast"] == "best-of-20" else ""),
                   "cells": [f"{_fmt(r[f'{s}_ade'])} / {_fmt(r[f'{s}_fde'])}" for s in ETH_UCY_SPLITS + ("mean",)]}
                  for r in _records(bench)]
    cv_check = None
    cv_row = bench[(bench["method"] == ANCHOR) & (bench["forecast"] == "deterministic")]
    if len(cv_row):
        r = cv_row.iloc[0]
        cv_check = [{"split": s, "ours": f"{_fmt(r[f'{s}_ade'])} / {_fmt(r[f'{s}_fde'])}",
                     "expected": f"{CV_PROTOCOL[s][0]:.3f} / {CV_PROTOCOL[s][1]:.3f}",
                     "match": bool(abs(r[f"{s}_ade"] - CV_PROTOCOL[s][0]) <= 0.0015
                                   and abs(r[f"{s}_fde"] - CV_PROTOCOL[s][1]) <= 0.0015)}
                    for s in ETH_UCY_SPLITS + ("mean",)]

    hyp_summary = []
    for h in HYPOTHESES:
        g = hypotheses[hypotheses["variant"] == h.variant]
        cells = [{"panel": f"{r['dataset']}/{r['split']}", "verdict": r["verdict"],
                  "diff": _ci(r["diff"], r["diff_lo"], r["diff_hi"]), "p_holm": _fmt_p(r["p_holm"])}
                 for r in _records(g)]
        judged = g[g["verdict"].isin(["held", "did not hold", "inconclusive"])]
        counts = judged["verdict"].value_counts()
        overall = ("not tested" if judged.empty else
                   f"held in {counts.get('held', 0)}, did not hold in {counts.get('did not hold', 0)}, "
                   f"inconclusive in {counts.get('inconclusive', 0)} of {len(judged)} split(s)")
        hyp_summary.append({"label": label(h.variant), "statement": h.statement, "expected": h.expected,
                            "overall": overall, "cells": cells})

    prov = dict(provenance) if provenance is not None else collect_provenance(config)
    n_seeds = sorted(int(n) for n in summary["n_seeds"].dropna().unique())
    stats_tables = [{"subset": s, "metric": m, "rows": _stats_rows(summary, s, m, methods, panels, na)}
                    for s in [headline] + [x for x in subsets if x != headline]
                    for m in stats.SUMMARY_METRICS]
    context = {
        "title": "MEDIRL ablation study: results",
        "headline": headline, "subsets": subsets, "panels": [f"{d}/{s}" for d, s in panels],
        "variants": variant_sections, "loss_all_uri": uris["loss_all"],
        "loss_all_fig": 2 * len(variants) + 1,
        "diff_uris": [{"ref": label(ref), "uri": uris[f"diff_vs_{ref}"]} for ref in (REFERENCE, ANCHOR)
                      if f"diff_vs_{ref}" in uris],
        "rankings": rankings, "fahad": FAHAD_2018, "repro_rows": repro_rows,
        "replication_ranking": ", ".join(label(m) for m in REPLICATION_2024_RANKING), "our_rank": our_rank,
        "stats_tables": stats_tables, "seed_notes": [stats.seed_count_note(n) for n in n_seeds],
        "bench_rows": bench_rows, "bench_splits": list(ETH_UCY_SPLITS) + ["mean"],
        "bench_subset": cfg.benchmark_subset, "bench_ran": not bench.empty, "published": PUBLISHED_ETH_UCY,
        "cv_check": cv_check, "hypotheses": hyp_summary,
        "na": [{"dataset": d, "variant": v, "label": label(v), "reason": r} for (d, v), r in na.items()],
        "config_yaml": yaml.safe_dump(dict(config), sort_keys=False, default_flow_style=None),
        "prov": prov, "table_files": {k: str(p) for k, p in tables.items()},
    }
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(Path(template).parent)),
                             autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    html = env.get_template(Path(template).name).render(**context)
    out_html.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_html.with_name(out_html.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    os.replace(tmp, out_html)
    return ReportArtifacts(html=out_html, figures=figures, tables=tables)
