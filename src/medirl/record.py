"""A run's record, ``model.json``: what a model run was trained as, how it went, and its scoring time.

One typed object (:class:`RunRecord`), written once by :func:`medirl.train.save_run` (the
model job writes it after scoring the run; a model trained alone has no scoring fields) and
read with :func:`read_record` by everything that reads it: :func:`medirl.train.load_checkpoint`,
``python -m medirl forecast``, the report's training histories and :mod:`medirl.jobtimes`.
No torch here: the report and the job-time summary read records without importing it.

A record is refused, naming its file, when it is not JSON, lacks a field or has one of the
wrong type: a ``model.json`` written before the record gained its present fields is not read
as if it were one (rerun the run). The fields with a default may be absent: a record without
``cv_blend_fit`` is a run that fitted no forecast setting, one without ``trained_by`` a run that
trained its own network, one without ``deterministic_choice`` a run that chose among no other networks.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from typing import Literal

import pandas as pd

from medirl.blend import BlendFit
from medirl.choice import DeterministicChoice
from medirl.configuration import parse_config
from medirl.fileio import rebuild_advice
from medirl.layout import RunKey
from medirl.settings import FIT
from medirl.variant import Variant

__all__ = ["LOSS_COLUMNS", "RunRecord", "read_record", "read_losses", "rerun_advice", "training_digest", "FORECAST_ONLY"]

LOSS_COLUMNS = ("epoch", "train_loss", "val_loss")
"""Columns of a run's per-epoch losses (:data:`medirl.layout.LOSSES_CSV`): epoch 1-based, then the two mean losses."""


@dataclass(frozen=True)
class RunRecord:
    """One model run's ``model.json`` (module docstring)."""

    run: RunKey
    """The run: dataset, split, subset, method (the variant's name) and seed (of the network's
    initialisation, the shuffling and the sampled forecasts)."""
    variant: Variant
    """Every setting of the variant as it ran on these data (:meth:`medirl.variant.Variant.for_data`)."""
    channel_names: tuple[str, ...]
    """The network's input channels, in order (:func:`medirl.features.channel_names`)."""
    n_states: int
    """States of the variant's lattice (the number of outputs of a cellwise network)."""
    state_dict_sha256: str
    """:func:`medirl.train.state_dict_digest` of the trained weights: a ``model.pt`` that is not them is refused."""
    training_sha256: str
    """:func:`training_digest` of ``variant``: a record whose training settings were edited is refused."""
    epochs_run: int
    """Epochs trained (early stopping may end before ``TrainConfig.epochs``)."""
    best_epoch: int
    """The epoch (1-based) whose weights were kept: the lowest monitored loss."""
    best_loss: float
    """That lowest monitored loss."""
    monitored: Literal["val_loss", "train_loss"]
    """The loss early stopping watched: the validation loss, or the training loss where there are no validation windows."""
    n_train: int
    """Training windows (before any mirror images)."""
    n_val: int
    """Validation windows."""
    train_seconds: float
    """Wall seconds of the whole training: features, epochs and validation."""
    epoch_seconds: tuple[float, ...]
    """Wall seconds of each epoch: its training pass and its validation loss."""
    torch_version: str
    """``torch.__version__`` of the training process."""
    device: str
    """The torch device it trained on (``cpu``, ``cuda:0``)."""
    n_test: int | None
    """Windows the run was scored on in its job; None for a model trained without scoring."""
    forecast_seconds: float | None
    """Wall seconds of forecasting and scoring those windows (:func:`medirl.scoring.score_run`); None like ``n_test``."""
    cv_blend_fit: BlendFit | None = None
    """With ``cv_blend: fit``: the weight fitted on the run's validation windows after training, with the
    validation ADE of every weight of the grid (:mod:`medirl.blend`); None for a variant that fits nothing
    (a record without this field is such a run's)."""
    trained_by: RunKey | None = None
    """The run whose trained network this run forecasts with (:meth:`medirl.study.Study.trained_by`: an entry
    that changes only forecast settings), or None for a run that trained its own. Such a run's training fields
    (epochs, losses, ``state_dict_sha256``) are that run's; its ``train_seconds`` is 0 and ``epoch_seconds`` empty:
    no epoch ran in its job."""
    deterministic_choice: DeterministicChoice | None = None
    """With ``deterministic_from``: the network chosen on the run's validation windows to give its deterministic
    forecast, with every candidate's validation ADE (:mod:`medirl.choice`); None for a run whose deterministic
    forecast is its own network's by its settings (a record without this field is such a run's)."""

    @property
    def forecast_variant(self) -> Variant:
        """:attr:`variant` as it forecasts: ``cv_blend: fit`` replaced by the weight :attr:`cv_blend_fit` recorded.

        A ValueError, naming the run, where the variant fits its weight but the record holds none."""
        predict = self.variant.predict
        if not predict.fits_cv_blend:
            return self.variant
        if self.cv_blend_fit is None:
            raise ValueError(f"{self.run.path()}: cv_blend is {FIT!r} but the record holds no fitted weight "
                             f"(cv_blend_fit): the model was not fitted on its validation windows "
                             f"(medirl.scoring.fit_forecast_settings); {rerun_advice(self.run.model_json())}")
        return dataclasses.replace(self.variant, predict=dataclasses.replace(predict, cv_blend=self.cv_blend_fit.weight))

    def to_json(self) -> str:
        """The record as ``model.json`` text (sorted keys; :func:`read_record` reads it back)."""
        return json.dumps({**dataclasses.asdict(self), "variant": self.variant.to_dict()}, indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, d: object, where: str) -> "RunRecord":
        """The record of mapping ``d``; ``where`` (its file) names it in every error."""
        if not isinstance(d, dict):
            raise ValueError(f"{where}: a run record is a JSON object, got {type(d).__name__}")
        missing = [f.name for f in dataclasses.fields(cls) if f.name not in d and f.default is dataclasses.MISSING]
        if missing:
            raise ValueError(f"{where}: not a run record of this version of medirl (no {', '.join(missing)}); "
                             f"it was written before the record had these fields: {rerun_advice(where)}")
        try:
            return parse_config(cls, d, f"{where}: record")
        except ValueError as exc:  # a field this version reads otherwise, or a setting it no longer has
            raise ValueError(f"{exc}; a record this version cannot read: {rerun_advice(where)}") from None


def read_losses(path: str | os.PathLike) -> pd.DataFrame:
    """A run's per-epoch losses (:data:`medirl.layout.LOSSES_CSV`); other columns or no row is a ValueError naming
    it and how to rerun its job (:func:`rerun_advice`)."""
    losses = pd.read_csv(path)
    if tuple(losses.columns) != LOSS_COLUMNS or losses.empty:
        raise ValueError(f"{path}: expected columns {','.join(LOSS_COLUMNS)} and at least one row; {rerun_advice(path)}")
    return losses


def rerun_advice(path: str | os.PathLike) -> str:
    """How to rerun the model job of the run whose train file is ``path`` (both of its output
    folders, :func:`medirl.fileio.rebuild_advice`), or which rule reruns it where ``path`` is not a run's file."""
    try:
        job = RunKey.from_train_file(path).job()
    except ValueError:
        return "rerun its model job (rule model: its folders under results/train and results/eval)"
    return rebuild_advice(job.train_dir(), job.eval_dir())


def read_record(path: str | os.PathLike) -> RunRecord:
    """The run record in file ``path``; an unreadable file, invalid JSON or a bad record is a ValueError naming it."""
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable model record ({exc})") from None
    return RunRecord.from_dict(d, where=str(path))


FORECAST_ONLY = "predict"
"""The concept of the settings that act only after training (:class:`medirl.settings.PredictConfig`):
they may differ from the record's when a kept model forecasts (``python -m medirl forecast --set``)."""


def training_digest(variant: Variant) -> str:
    """SHA-256 of every setting the network was trained with (sorted JSON of the variant without
    its :data:`FORECAST_ONLY` settings: lattice, features, model, train). The record stores it beside
    the variant, so a record whose training settings were edited (another lattice, ``gamma`` or
    ``sam_ring_edges``, the same number of weights) is refused rather than forecast with."""
    trained = {k: v for k, v in variant.to_dict().items() if k != FORECAST_ONLY}
    return hashlib.sha256(json.dumps(trained, sort_keys=True).encode()).hexdigest()
