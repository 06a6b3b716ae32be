"""The deterministic forecast chosen per run from a short list of networks on its validation windows (no torch).

An entry with ``deterministic_from: [other, ...]`` (:attr:`medirl.settings.PredictConfig.deterministic_from`)
trains its own network and may take its deterministic forecast from the networks the named entries
trained in the same cell with the same seed (another lattice, another reward network). Each run
chooses by this rule, after training and before any test window is forecast:

- **candidates**: its own network first, then the named entries' networks, in the order given;
- **criterion**: the mean ADE of each candidate's deterministic forecast of the run's validation
  windows, under the run's own blend setting (``cv_blend: fit``: the weight each candidate fits on
  those windows, :mod:`medirl.blend`; a fixed weight: that weight for every candidate);
- **choice**: the candidate of lowest validation ADE if it is at least :data:`MARGIN` below the run's
  own network's, else its own (:func:`choose`): a tie goes to the network that also gives the
  sampled forecasts, so the forecasts of one run come from one network unless the validation windows
  say otherwise.

The test windows are then forecast once: the sampled forecasts (best-of-K, KDE-NLL) are always the
run's own network's; the deterministic forecast, and the deterministic member of the K-means set
(:mod:`medirl.sampling`), the chosen one's (:func:`medirl.scoring.score_run`). The candidates, their
weights, their validation ADEs and the choice are the run's :class:`DeterministicChoice`, stored in
its record (``model.json``, :attr:`medirl.record.RunRecord.deterministic_choice`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MARGIN", "DeterministicChoice", "choose"]

MARGIN = 0.005
"""Metres of validation ADE by which another network must beat the run's own to give its deterministic
forecast: the margin of every validation round (``docs/tuning.md``, "The rule"), about one seed's noise."""


@dataclass(frozen=True)
class DeterministicChoice:
    """Which network gave a run's deterministic forecast, and the validation numbers that chose it."""

    candidates: tuple[str, ...]
    """The entries whose networks competed: the run's own entry first, then its ``deterministic_from``."""
    weights: tuple[float, ...]
    """The blend weight each candidate forecasts with (fitted on the validation windows, or the fixed one)."""
    val_ade: tuple[float, ...]
    """Mean validation ADE (m) of each candidate's deterministic forecast at its weight."""
    n_val: int
    """Validation windows forecast."""
    chosen: str
    """The candidate whose deterministic forecast the run's test windows get (:func:`choose`)."""

    def __post_init__(self) -> None:
        if not len(self.candidates) == len(self.weights) == len(self.val_ade) or self.chosen not in self.candidates:
            raise ValueError(f"DeterministicChoice: {len(self.candidates)} candidates, {len(self.weights)} weights "
                             f"and {len(self.val_ade)} ADEs, chosen {self.chosen!r}: not one of each per candidate")

    @property
    def weight(self) -> float:
        """The blend weight of the chosen candidate."""
        return self.weights[self.candidates.index(self.chosen)]

    @property
    def chose_other(self) -> bool:
        """True when another entry's network gave the deterministic forecast."""
        return self.chosen != self.candidates[0]


def choose(candidates: tuple[str, ...], val_ade: tuple[float, ...], margin: float = MARGIN) -> str:
    """The candidate whose deterministic forecast a run takes (module docstring): the one of lowest
    validation ADE among ``candidates[1:]`` (the first of equal ones) if it is at least ``margin``
    below ``candidates[0]``'s (the run's own network), else ``candidates[0]``."""
    if len(candidates) != len(val_ade) or not candidates:
        raise ValueError(f"choose: need one validation ADE per candidate, got {list(candidates)} and {list(val_ade)}")
    if len(candidates) == 1:
        return candidates[0]
    others = list(val_ade[1:])
    best = min(range(len(others)), key=others.__getitem__)
    return candidates[1 + best] if others[best] <= val_ade[0] - margin else candidates[0]
