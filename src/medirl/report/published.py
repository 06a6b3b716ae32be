"""Published numbers, the paper's hypotheses and the display names the report prints.

Everything here is quoted from a paper, each constant labelled with its source; no
number of this run lives here. The study vocabulary (which methods are baselines,
which variant is the reference) is :mod:`medirl.study`'s.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import NamedTuple

from medirl import study
from medirl.baselines import BaselineSpec
from medirl.settings import BEST_OF_K  # noqa: F401  (K of every best-of-K score; the page reads it here)

#: Display names of the variants: the paper's wording; a new ablation shows its own name.
VARIANT_LABELS = {
    study.REFERENCE: "Original",
    "no_hidden_layer": "Removed Hidden Layer",
    "no_state_dim": "Removed State Dimension",
    "no_discount": "Removed Discount Factor",
    "leaky_relu": "Leaky ReLU instead of ReLU",
    "mse_loss": "Mean Squared Error instead of Max Entropy",
    "extended": "Extended: this project's extension (not the paper's model)",
}

#: Variants that are this project's extensions, not ablations of the paper's model: the
#: report labels them so and keeps them out of the paper's ranking and hypotheses.
EXTENSIONS = ("extended",)
#: How an extension is labelled, and the mark after its name where only the name fits
#: (figure legends and axis ticks, which then carry the note as a footnote).
EXTENSION_NOTE = "this project's extension (not the paper's model)"
EXTENSION_MARK = "†"

def sampled_baselines(baselines: Mapping[str, BaselineSpec]) -> tuple[str, ...]:
    """The names of ``baselines`` (a study's, :attr:`medirl.study.Study.baselines`) with sampled
    forecasts (best-of-K and KDE-NLL scores), in their order."""
    return tuple(name for name, b in baselines.items() if b.sampled)


def clustered_baselines(baselines: Mapping[str, BaselineSpec]) -> tuple[str, ...]:
    """Of :func:`sampled_baselines`, the ones whose K forecasts are the shared reduction of their
    draws (not a kind's own raw draws, as CVM-S keeps)."""
    return tuple(name for name in sampled_baselines(baselines) if baselines[name].kind_spec.reduction is None)

#: How a best-of-20 number of this run is labelled: a minimum per agent (Trajectron++ convention).
BEST_OF_20 = f"best-of-{BEST_OF_K}: per-agent minimum over K = {BEST_OF_K} samples, Trajectron++ convention"
#: What each stochastic baseline kind is, for the report's glossary (``{heading_sd_deg}``: the entry's own).
BASELINE_NOTES = {
    "cv_sampled": "constant-velocity samples, each with its own heading offset and speed factor, whose two noise "
                  "levels are fitted by maximum likelihood on each split's training windows (never on test); its "
                  "draws go through the same best-of-K reduction as the models', so a comparison is of the model, "
                  "not of the sampler",
    "cvm_s": "Schöller et al. 2020's CVM-S: the last observed displacement rotated by one angle drawn from "
             "N(0, {heading_sd_deg:g}°) per sample and kept at that speed for the 12 steps; nothing is fitted, and "
             f"its K = {BEST_OF_K} forecasts are its raw draws (as defined), so it has no clustered row",
}


def baseline_note(spec: BaselineSpec) -> str:
    """What a stochastic baseline entry is, with its own parameters."""
    return BASELINE_NOTES[spec.kind].format(heading_sd_deg=spec.heading_sd_deg)
#: The benchmark rows of best-of-20 over the first K draws as drawn (most papers' number).
RAW = f"best-of-{BEST_OF_K}, raw draws"
#: The benchmark rows of the KDE-NLL of the forecaster's draws.
KDE_NLL = "KDE-NLL (nats; Trajectron++ definition)"


def clustered(draws: int) -> str:
    """The benchmark rows of best-of-20 over ``draws`` draws reduced to K (``base: reduction``, e.g. K-means)."""
    return f"best-of-{BEST_OF_K}, {draws} draws clustered to {BEST_OF_K}"


#: The display names the study being reported gives its variants (ablations entries' ``label``),
#: set by :func:`configured_labels` while a report is drawn.
_CONFIGURED_LABELS: dict[str, str] = {}
#: The study's variants that extend an extension (:func:`extension_family`), set likewise.
_CONFIGURED_EXTENSIONS: set[str] = set()


@contextmanager
def configured_labels(labels: Mapping[str, str], extensions: Iterable[str] = ()) -> Iterator[None]:
    """Within the block, :func:`label` names each variant of ``labels`` by its configured display name,
    and :func:`is_extension` counts each of ``extensions`` (:func:`extension_family`) as an extension."""
    saved, saved_extensions = dict(_CONFIGURED_LABELS), set(_CONFIGURED_EXTENSIONS)
    _CONFIGURED_LABELS.update(labels)
    _CONFIGURED_EXTENSIONS.update(extensions)
    try:
        yield
    finally:
        _CONFIGURED_LABELS.clear()
        _CONFIGURED_LABELS.update(saved)
        _CONFIGURED_EXTENSIONS.clear()
        _CONFIGURED_EXTENSIONS.update(saved_extensions)


def extension_family(parents: Mapping[str, str]) -> frozenset[str]:
    """The variants whose chain of ``extends`` (``parents``: :attr:`medirl.study.Study.parents`) reaches an
    :data:`EXTENSIONS` entry: an ablation of the extension is an extension too, never ranked with the paper's."""
    def root(name: str) -> str:
        while name in parents:
            name = parents[name]
        return name

    return frozenset(name for name in parents if root(name) in EXTENSIONS)


def is_extension(method: str) -> bool:
    """True for this project's extensions (:data:`EXTENSIONS`) and, while a report is drawn, the ablations of
    them (:func:`configured_labels`)."""
    return method in EXTENSIONS or method in _CONFIGURED_EXTENSIONS


def label(method: str) -> str:
    """Display name of a method: its configured ``label``, a variant's paper wording, a baseline's
    study label, else the name."""
    return (_CONFIGURED_LABELS.get(method) or VARIANT_LABELS.get(method)
            or study.BASELINE_LABELS.get(method, method))


def tag(method: str) -> str:
    """A method's name where only a name fits; an extension's ends in :data:`EXTENSION_MARK`."""
    return method + EXTENSION_MARK if is_extension(method) else method


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of Gupta & Gunukula (2024), judged on the ADE difference to the reference variant."""

    variant: str
    """Ablation variant the hypothesis is about."""
    statement: str
    """The hypothesis in the paper's words (paraphrased)."""
    expected: str
    """Predicted sign of ADE(variant) - ADE(reference): 'lower' or 'higher'."""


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
    study.REFERENCE: 1.12, "no_hidden_layer": 1.14, "no_state_dim": 0.91,
    "no_discount": 1.13, "leaky_relu": 1.15, "mse_loss": 1.15,
}
REPLICATION_2024_RANKING = ("no_state_dim", study.REFERENCE, "no_discount", "no_hidden_layer", "mse_loss", "leaky_relu")
#: ETH/UCY mean over the five splits (ADE, FDE in m), reported by others.
PUBLISHED_ETH_UCY = (
    ("Linear", "0.79", "1.59", "Gupta et al., Social GAN, CVPR 2018, Table 1"),
    ("Social-LSTM", "0.72", "1.54", "Alahi et al., CVPR 2016, as reported by Gupta et al. 2018"),
    # Social-GAN's best-of-20 takes the minimum over a whole scene's joint sample (one of 20
    # samples for all agents together), not per agent as this run's best-of-20.
    ("Social-GAN (SGAN-20VP-20), best-of-20: minimum over a whole scene's joint sample, "
     "not comparable with per-agent numbers", "0.61", "1.21", "Gupta et al., Social GAN, CVPR 2018"),
    ("Trajectron++, best-of-20 (per-agent minimum over K = 20 samples), after the velocity-leak fix",
     "≈0.32", "≈0.55",
     "Salzmann et al., ECCV 2020 (arXiv:2001.03093), corrected code release"),
    # CVM-S's evaluation keeps every sequence of 10 frames and more, with the missing future steps
    # masked, so many of its windows are short-future ones; on the exact Social-GAN windows
    # (this run's cvm_s rows) the same sampler scores much higher.
    ("CVM-S, best-of-20 raw draws, scored on windows with partial futures (sequences of 10 frames and more, "
     "masked): not comparable with this run's exact Social-GAN windows, where this run's cvm_s row is the same sampler",
     "0.28", "0.56", "Schöller et al., RA-L 2020, \"What the constant velocity model can teach us about "
     "pedestrian motion prediction\""),
)
#: The five ETH/UCY leave-one-scene-out splits in the benchmark's order (Social-GAN, CVPR 2018).
ETH_UCY_SPLITS = ("eth", "hotel", "univ", "zara1", "zara2")
class ProtocolCV(NamedTuple):
    """Constant velocity's numbers on one split under the exact Social-GAN window protocol."""

    ade: float
    fde: float
    n_windows: int | None = None
    """Test windows of the split (None for the mean over splits)."""
    nl_ade: float | None = None
    """ADE over the windows whose future is non-linear (None for the mean over splits)."""


#: Constant velocity under the exact Social-GAN window protocol on the shared files, per split
#: and the mean of the five (MISSION.md); a faithful loader reproduces them to +-0.001 m. The
#: report's protocol check and the data tests read them here.
CV_PROTOCOL = {
    "eth": ProtocolCV(0.995, 2.234, 181, 1.088), "hotel": ProtocolCV(0.323, 0.617, 1053, 0.398),
    "univ": ProtocolCV(0.524, 1.165, 24334, 0.611), "zara1": ProtocolCV(0.431, 0.960, 2253, 0.455),
    "zara2": ProtocolCV(0.326, 0.728, 5833, 0.581), "mean": ProtocolCV(0.520, 1.141),
}
#: Largest |ours - CV_PROTOCOL| (m) still counted as a match (the protocol's rounding plus 0.001 m).
CV_PROTOCOL_TOLERANCE = 0.0015
