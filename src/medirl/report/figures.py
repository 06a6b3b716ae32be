"""The report's figures: matplotlib (Agg backend) in seaborn's look, one PNG per figure.

:func:`draw_figures` draws them all for the headline subset, writes each PNG and
returns it also as a base64 ``data:`` URI for the self-contained page.
"""

from __future__ import annotations

import base64
import io
import math
import multiprocessing
import textwrap
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless rendering inside Snakemake jobs; must precede pyplot

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from medirl import study  # noqa: E402
from medirl.conditions import FACTORS, pooled_conditions  # noqa: E402
from medirl.report.scope import ReportScope  # noqa: E402
from medirl.report.published import EXTENSION_MARK, EXTENSION_NOTE, is_extension, label, tag  # noqa: E402

#: Grey of the anchor baseline and of the other baselines (variants get tab10 colours).
ANCHOR_GREY, BASELINE_GREY = (0.35, 0.35, 0.35), (0.65, 0.65, 0.65)
#: Line styles that tell apart the baselines sharing :data:`BASELINE_GREY` in a line plot.
BASELINE_STYLES = ("--", ":", "-.")
#: Index of tab10's grey, which only baselines wear.
TAB10_GREY = 7
#: Left edge (figure fraction) of a legend drawn beside the panels.
LEGEND_X = 0.86
#: Margin (inches) around a figure's drawn content when it is saved.
PAD_INCHES = 0.08


def palette(methods: Sequence[str], baselines: Sequence[str]) -> dict[str, tuple]:
    """One fixed colour per method across all figures (``baselines`` in greys).

    Variants take tab10's colours without its grey (kept for the baselines), then, beyond
    nine variants, evenly spaced hues of HUSL, so that no variant shares a colour or looks
    like a baseline.
    """
    variants = [m for m in methods if m not in baselines]
    colours = [c for i, c in enumerate(sns.color_palette("tab10", 10)) if i != TAB10_GREY]
    if len(variants) > len(colours):
        colours = sns.color_palette("husl", len(variants))
    out = dict(zip(variants, colours))
    for m in methods:
        if m in baselines:
            out[m] = ANCHOR_GREY if m == study.ANCHOR else BASELINE_GREY
    return out


def figure_title(fig: plt.Figure, text: str, fontsize: float = 11) -> None:
    """``fig.suptitle(text)`` wrapped to the figure's width, so a long name is never cut off
    at the edges (a centred one-line title wider than the figure loses both ends)."""
    # A character of the default sans-serif font is about 0.6 em wide.
    width = max(20, int(fig.get_figwidth() * 72 / (0.6 * fontsize)))
    wrapped = textwrap.fill(text, width=width)
    fig.suptitle(wrapped, fontsize=fontsize)
    # Each extra line of the title takes its height (1.2 em) from the top of the panels.
    extra = 1.2 * fontsize / 72 * wrapped.count("\n") / fig.get_figheight()
    fig.subplots_adjust(top=fig.subplotpars.top - extra)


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
    figure_title(fig, f"Epoch Training Loss: {label(variant)}")
    return fig


def _ade_stairs(ax, values: dict[str, np.ndarray], variant: str, palette) -> None:
    """Density step histograms of per-window ADE, the right tail clipped at the 99th percentile."""
    # Clip the long right tail at the 99th percentile so the bulk stays readable.
    hi = float(np.quantile(np.concatenate(list(values.values())), 0.99))
    edges = np.linspace(0.0, hi, 41)
    for m, v in values.items():
        density, _ = np.histogram(np.minimum(v, hi), bins=edges, density=True)
        ax.stairs(density, edges, color=palette[m], fill=m == variant, alpha=0.35 if m == variant else 1.0,
                  lw=1.2, label=tag(m))


def fig_variant_ade(per_window: pd.DataFrame, summary: pd.DataFrame, variant: str, subset: str, panels,
                    not_applicable, palette) -> plt.Figure:
    """Average Displacement of one variant: per-window ADE distribution beside the anchor baseline.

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
        values = {m: pw.loc[pw["method"] == m, "ade"].to_numpy() for m in (variant, study.ANCHOR)}
        values = {m: v for m, v in values.items() if v.size}
        if variant not in values:
            _na_panel(ax, title, "no evaluation")
            continue
        _ade_stairs(ax, values, variant, palette)
        parts = []
        for m in values:
            r = ade[(ade["dataset"] == dataset) & (ade["split"] == split) & (ade["method"] == m)]
            if not r.empty:
                ax.axvline(float(r["mean"].iloc[0]), color=palette[m], ls="--", lw=1)
                parts.append(f"{study.ANCHOR + ' ' if m == study.ANCHOR else ''}{float(r['mean'].iloc[0]):.3f} m")
        if legend:
            ax.legend(fontsize=7)
            legend = False
        ax.set_title(f"{title}: " + " | ".join(parts), fontsize=9)
        ax.set_xlabel("ADE per window (m)")
        ax.set_ylabel("density")
    figure_title(fig, f"Average Displacement: {label(variant)} vs {label(study.ANCHOR).lower()} ({subset})")
    return fig


def fig_all_losses(hist: pd.DataFrame, variants: Sequence[str], panels, palette) -> plt.Figure:
    """All variants' training curves: train loss / its first-epoch value, mean over seeds.

    Normalised because the MaxEnt negative log-likelihood and the MSE objective have
    different units; the ratio shows how far each variant's training went.
    """
    fig, axes = _grid(len(panels), right=LEGEND_X - 0.02)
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
    handles = [Line2D([], [], color=palette[v], label=tag(v)) for v in variants]
    figure_title(fig, "Training curves of all variants")
    # Beside the panels (right of the subplots' right edge); the saved figure extends to hold it.
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(LEGEND_X, 0.5), fontsize=8, title="variant")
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
        ax.set_yticks(range(len(shown)), [tag(m) for m in shown], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(f"{dataset}/{split}", fontsize=9)
        ax.set_xlabel(f"ADE difference to {reference} (m)")
    figure_title(fig, f"Paired ADE difference to {label(reference)} ({subset}; {ci_level:.0%} CI)")
    return fig


def fig_conditions(table: pd.DataFrame, methods: Sequence[str], baselines: Sequence[str], subset: str,
                   palette) -> plt.Figure:
    """Mean ADE per condition bin (:mod:`medirl.conditions`), one panel per factor and dataset (its
    splits pooled), a line per method (the baselines other than the anchor, which share a grey,
    dashed and dotted); an empty ``table`` gives one panel saying so."""
    others = [m for m in methods if m in baselines and m != study.ANCHOR]
    style = {m: BASELINE_STYLES[others.index(m) % len(BASELINE_STYLES)] if m in others else "-" for m in methods}
    shown = pooled_conditions(table)
    panels = [(d, f) for d in dict.fromkeys(shown["dataset"]) for f in FACTORS] if len(shown) else []
    fig, axes = _grid(max(1, len(panels)))
    if not panels:
        _na_panel(axes[0], "conditions", f"no per-window conditions: subset {subset} did not run")
    for ax, (dataset, factor) in zip(axes, panels):
        g = shown[(shown["dataset"] == dataset) & (shown["factor"] == factor)]
        labels = [b for b in FACTORS[factor][2] if b in set(g["bin"])]
        for m in methods:
            r = g[g["method"] == m].set_index("bin").reindex(labels)
            if r["ade"].notna().any():
                ax.plot(range(len(labels)), r["ade"], style[m], marker="o", color=palette[m], lw=1.2, ms=3,
                        label=tag(m))
        ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.set_title(f"{dataset}: {factor.replace('_', ' ')}", fontsize=9)
        ax.set_xlabel(textwrap.fill(FACTORS[factor][3], 40), fontsize=7)
        ax.set_ylabel("ADE (m)")
    if panels:
        handles = [Line2D([], [], color=palette[m], ls=style[m], label=tag(m)) for m in methods
                   if m in set(shown["method"])]
        fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, title="method")
    figure_title(fig, f"Where methods win and lose: ADE by condition ({subset})")
    return fig


def _mark_extensions(fig: plt.Figure, methods: Sequence[str]) -> plt.Figure:
    """Footnote what :data:`EXTENSION_MARK` means when the figure names an extension."""
    if any(is_extension(m) for m in methods):
        fig.text(0.01, 0.005, f"{EXTENSION_MARK} {EXTENSION_NOTE}", fontsize=7, va="bottom")
    return fig


def _png(fig: plt.Figure, path: Path, dpi: int) -> str:
    """Write the figure to ``path`` and return it as a base64 data URI.

    Saved to the bounding box of everything drawn (tick labels, titles, legends and
    footnotes included), so that no text is cut at the figure's edge.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight", pad_inches=PAD_INCHES)
    plt.close(fig)
    data = buf.getvalue()
    path.write_bytes(data)
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _look():
    """seaborn's look, scoped to the figures drawn inside it (no global rcParams change for the caller)."""
    return plt.rc_context({**sns.axes_style("whitegrid"), **sns.plotting_context("paper")})


def draw_condition_figure(table: pd.DataFrame, scope: ReportScope, subset: str, path: Path, dpi: int) -> str:
    """:func:`fig_conditions` of ``table`` written to ``path``; returns it as a data URI."""
    return _draw((path, dpi, fig_conditions,
                  (table, scope.methods, scope.baselines, subset, palette(scope.methods, scope.baselines))))


def _marked(methods: Sequence[str], build: Callable[..., plt.Figure], *args) -> plt.Figure:
    """``build(*args)`` with :func:`_mark_extensions`' footnote for ``methods``."""
    return _mark_extensions(build(*args), methods)


def _draw(task: tuple[Path, int, Callable[..., plt.Figure], tuple]) -> str:
    """Draw one figure, ``(path, dpi, build, args)``: ``build(*args)`` in the report's look, written to
    ``path`` by :func:`_png`; returns its data URI."""
    path, dpi, build, args = task
    with _look():
        return _png(build(*args), path, dpi)


def _draw_all(tasks: list[tuple[Path, int, Callable[..., plt.Figure], tuple]], workers: int) -> list[str]:
    """:func:`_draw` of every task, in order; in ``workers`` forked processes when more than one and the
    platform forks (a forked worker inherits the page's configured labels), else one after the other.
    matplotlib draws each figure the same way in any process, so the files are the same bytes."""
    if workers <= 1 or len(tasks) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [_draw(task) for task in tasks]
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks)),
                             mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(_draw, tasks))


def draw_figures(scope: ReportScope, summary: pd.DataFrame, per_window: pd.DataFrame, hist: pd.DataFrame,
                 ci_level: float, assets: Path, dpi: int, workers: int = 1) -> tuple[dict[str, Path], dict[str, str]]:
    """Every figure of the headline subset: returns (name -> PNG file in ``assets``, name -> data URI),
    drawn in ``workers`` processes (:func:`_draw_all`).

    Per variant ``loss_{v}`` and ``ade_{v}``; ``loss_all``; ``diff_vs_{ref}`` for each
    comparison reference that ran. ``per_window`` and ``hist`` hold the headline subset.
    """
    colours = palette(scope.methods, scope.baselines)
    na, panels = scope.not_applicable, scope.panels
    builds: dict[str, tuple[Callable[..., plt.Figure], tuple]] = {}
    for v in scope.variants:
        builds[f"loss_{v}"] = fig_variant_loss, (hist, v, panels, na, colours[v])
        # only the rows the figure reads, so that a worker is not sent every method's windows per variant
        own_rows = per_window[per_window["method"].isin([v, study.ANCHOR])]
        builds[f"ade_{v}"] = _marked, ([v], fig_variant_ade, own_rows, summary, v, scope.headline, panels, na,
                                       colours)
    builds["loss_all"] = _marked, (scope.variants, fig_all_losses, hist, scope.variants, panels, colours)
    for ref in scope.references:
        builds[f"diff_vs_{ref}"] = _marked, (scope.methods, fig_differences, summary, scope.headline, ref,
                                             scope.methods, panels, colours, ci_level)
    figures = {name: assets / f"{name}.png" for name in builds}
    uris = _draw_all([(figures[name], dpi, build, args) for name, (build, args) in builds.items()], workers)
    return figures, dict(zip(builds, uris))
