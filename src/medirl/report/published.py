"""Published numbers, the paper's hypotheses and the display names the report prints.

Everything here is quoted from a paper, each constant labelled with its source; no
number of this run lives here. The study vocabulary (which methods are baselines,
which variant is the reference) is :mod:`medirl.study`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

from medirl import study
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

#: Baselines with sampled forecasts (a best-of-K score), in :data:`medirl.study.BASELINES` order.
SAMPLED_BASELINES = tuple(name for name, b in study.BASELINES.items() if b.sample is not None)

#: How a best-of-20 number of this run is labelled: a minimum per agent (Trajectron++ convention).
BEST_OF_20 = f"best-of-{BEST_OF_K}: per-agent minimum over K = {BEST_OF_K} samples, Trajectron++ convention"


def label(method: str) -> str:
    """Display name of a method: a variant's paper wording, a baseline's study label, else the name."""
    return VARIANT_LABELS.get(method) or study.BASELINE_LABELS.get(method, method)


def tag(method: str) -> str:
    """A method's name where only a name fits; an extension's ends in :data:`EXTENSION_MARK`."""
    return method + EXTENSION_MARK if method in EXTENSIONS else method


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
)
#: The five ETH/UCY leave-one-scene-out splits in the benchmark's order (Social-GAN, CVPR 2018).
ETH_UCY_SPLITS = ("eth", "hotel", "univ", "zara1", "zara2")
#: Constant velocity under the exact Social-GAN window protocol on the shared files
#: (ADE, FDE per split and their mean); a faithful loader reproduces them to +-0.001 m.
CV_PROTOCOL = {
    "eth": (0.995, 2.234), "hotel": (0.323, 0.617), "univ": (0.524, 1.165),
    "zara1": (0.431, 0.960), "zara2": (0.326, 0.728), "mean": (0.520, 1.141),
}
#: Largest |ours - CV_PROTOCOL| (m) still counted as a match (the protocol's rounding plus 0.001 m).
CV_PROTOCOL_TOLERANCE = 0.0015
