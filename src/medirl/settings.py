"""Run settings: one small frozen config per concept, below every module that uses them.

A model variant (:class:`medirl.variant.Variant`) is one of each: the lattice
(:mod:`medirl.lattice`), the feature channels (:mod:`medirl.features`), the reward
network (:mod:`medirl.model`), the objective and optimiser (:mod:`medirl.train`) and the
forecast (:mod:`medirl.predict`). The configs and the vocabularies they validate against
live here, importing neither torch nor the modules that use them, so that
``variant`` (and with it ``medirl.study``, which the workflow imports to build the DAG)
sits below ``train`` and ``predict`` with no import cycle. Each field's docstring is
the reference for the flat variant key of the same name (``docs/DESIGN.md``,
"Variant settings"); every config is parsed by :func:`medirl.configuration.parse_config`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from medirl.configuration import check, parse_config

__all__ = ["LatticeConfig", "FeatureConfig", "ModelConfig", "TrainConfig", "PredictConfig",
           "CHANNEL_GROUPS", "STATE_DIMS", "ARCHITECTURES", "ACTIVATIONS", "LOSSES", "TIMINGS",
           "REDUCTIONS", "HORIZON", "BEST_OF_K", "FIT"]

HORIZON = 12
"""Lattice moves per forecast = future samples per window (one move per 0.4 s sample)."""

BEST_OF_K = 20
"""K of every best-of-K score: the ``ade_best20``/``fde_best20`` columns (:mod:`medirl.metrics`) and the
report are named for K = 20, so a study's ``n_samples`` must be 20 (:meth:`medirl.study.Study.from_config`)."""

CHANNEL_GROUPS = ("coords", "sam", "motion", "history", "scene")
"""Feature channel groups (:mod:`medirl.features` module docstring)."""
STATE_DIMS = ("x", "y", "z")
"""State coordinates of the ``coords`` channel group (z = the pedestrian's height)."""
ARCHITECTURES = ("dense", "cellwise")
"""Reward network architectures (:mod:`medirl.model` module docstring)."""
ACTIVATIONS = ("relu", "leaky_relu")
"""Activations after every hidden layer (``leaky_relu``: negative slope 0.01)."""
LOSSES = ("maxent", "mse")
"""Training objectives (:mod:`medirl.train` module docstring)."""
TIMINGS = ("expected_moves", "median")
"""Timing models of the deterministic forecast (:mod:`medirl.predict` module docstring)."""
FIT = "fit"
"""The value of ``cv_blend`` that fits the weight per run on its validation windows (:mod:`medirl.blend`)."""
REDUCTIONS = ("none", "kmeans")
"""Reductions of oversampled trajectories to the K forecasts (:mod:`medirl.sampling`)."""


def _at_least(config: object, **bounds: float) -> None:
    """:func:`~medirl.configuration.check` that each named field of ``config`` is >= its bound."""
    for name, least in bounds.items():
        value = getattr(config, name)
        check(value >= least, name, f"must be >= {least}, got {value}")


@dataclass(frozen=True)
class LatticeConfig:
    """Extent and cell size of the agent-centric lattice."""

    cells_forward: int = 12
    """Cells ahead of the pedestrian (12 = reachable by 12 forward moves = constant velocity)."""
    cells_back: int = 2
    """Cells behind the pedestrian (turning back)."""
    cells_side: int = 6
    """Cells to each side of the heading line."""
    min_cell_size: float = 0.1
    """Smallest cell edge in metres (cell = cell_scale × observed speed × dt, clamped to this)."""
    cell_scale: float = 1.0
    """Cell edge in units of the last observed step length (1 = one forward move is constant velocity)."""
    forward_moves: int = 1
    """Longest forward move per 0.4 s step, in cells: the moves are every (dx, dy) with
    ``-1 <= dx <= forward_moves`` and ``|dy| <= side_moves`` (1, 1 = stay + the 8 king moves).
    With ``cell_scale = 0.5`` and ``forward_moves = 3``, constant velocity is 2 cells per step
    and the lattice expresses stopping, half, normal and 1.5 × the observed speed."""
    side_moves: int = 1
    """Longest sideways move per step, in cells (see ``forward_moves``)."""

    def __post_init__(self) -> None:
        _at_least(self, cells_forward=1, cells_back=0, cells_side=0, forward_moves=1, side_moves=1)
        check(self.min_cell_size > 0, "min_cell_size", f"must be > 0 metres, got {self.min_cell_size}")
        check(self.cell_scale > 0, "cell_scale", f"must be > 0, got {self.cell_scale}")

    @property
    def n_states(self) -> int:
        """Cells of the lattice: ``(cells_back + 1 + cells_forward) * (2 cells_side + 1)``."""
        return (self.cells_back + 1 + self.cells_forward) * (2 * self.cells_side + 1)

    @property
    def n_actions(self) -> int:
        """Moves per step: every ``(dx, dy)`` of the box ``[-1, forward_moves] x [-side_moves, side_moves]``."""
        return (self.forward_moves + 2) * (2 * self.side_moves + 1)

    @classmethod
    def from_dict(cls, d: dict, where: str = "lattice") -> "LatticeConfig":
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class FeatureConfig:
    """Which per-state feature channels the reward network sees."""

    state_dims: tuple[str, ...] = ("x", "y", "z")
    """State coordinates in the ``coords`` channel: ``[x, y, z]`` or ``[x, y]`` (z = height)."""
    channels: tuple[str, ...] = ("coords", "sam", "motion")
    """Channel groups, any of ``coords``, ``sam``, ``motion``, ``history``, ``scene`` (walkable area,
    :mod:`medirl.scene`; needs the dataset's scene maps) (the speed-history
    group is opt-in: it did not lower the deterministic ADE; :mod:`medirl.features` module docstring)."""
    sam_sectors: int = 8
    """Angular sectors of the Social Affinity Map."""
    sam_ring_edges: tuple[float, ...] = (0.5, 1.0, 2.0)
    """Outer radii (m) of the SAM rings; the first ring starts at 0."""

    def __post_init__(self) -> None:
        check(len(self.state_dims) == len(set(self.state_dims)), "state_dims", f"duplicates in {list(self.state_dims)}")
        check(set(self.state_dims) <= set(STATE_DIMS), "state_dims", f"allowed {list(STATE_DIMS)}, got {list(self.state_dims)}")
        check({"x", "y"} <= set(self.state_dims), "state_dims", f"must contain x and y, got {list(self.state_dims)}")
        check(len(self.channels) > 0, "channels", "must name at least one channel group")
        check(len(self.channels) == len(set(self.channels)), "channels", f"duplicates in {list(self.channels)}")
        check(set(self.channels) <= set(CHANNEL_GROUPS), "channels", f"allowed {list(CHANNEL_GROUPS)}, got {list(self.channels)}")
        _at_least(self, sam_sectors=1)
        edges = self.sam_ring_edges
        check(len(edges) >= 1 and all(e > 0 for e in edges) and all(a < b for a, b in zip(edges, edges[1:])),
              "sam_ring_edges", f"must be positive and increasing, got {list(edges)}")

    @classmethod
    def from_dict(cls, d: dict, where: str = "features") -> "FeatureConfig":
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class ModelConfig:
    """Reward network architecture."""

    architecture: str = "dense"
    """``dense`` (paper: features -> hidden -> S rewards) or ``cellwise`` (per-state MLP)."""
    hidden_sizes: tuple[int, ...] = (4096, 2048)
    """Hidden layer widths, input side first; empty = linear reward."""
    activation: str = "relu"
    """``relu`` or ``leaky_relu`` (negative slope 0.01) after every hidden layer."""
    dense_pool: int = 3
    """Dense input only: block edge in cells over which per-state features are averaged."""
    action_reward: bool = False
    """Also learn a per-window reward r(a) for each move (a linear head on the start state's
    network input), so that a preferred step length — speeding up, slowing down — is
    expressible (:func:`medirl.mdp.soft_value_iteration`); False = the paper's state reward only."""

    def __post_init__(self) -> None:
        check(self.architecture in ARCHITECTURES, "architecture", f"allowed {list(ARCHITECTURES)}, got {self.architecture!r}")
        check(all(h >= 1 for h in self.hidden_sizes), "hidden_sizes", f"widths must be >= 1, got {list(self.hidden_sizes)}")
        check(self.activation in ACTIVATIONS, "activation", f"allowed {list(ACTIVATIONS)}, got {self.activation!r}")
        _at_least(self, dense_pool=1)

    @classmethod
    def from_dict(cls, d: dict, where: str = "model") -> "ModelConfig":
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class TrainConfig:
    """Objective and optimiser."""

    loss: str = "maxent"
    """``maxent`` (expert-path NLL; gradient E[mu] - mu_D) or ``mse`` (visitation squared error)."""
    gamma: float = 0.9
    """Discount of soft value iteration, in (0, 1]; the ``no_discount`` ablation sets 1.

    0.9, as the study's ``base`` (config/config.yaml). Far from the replication's assumed
    0.01: with gamma = 0.01 the soft policy is ``softmax(0.01 * V_{t+1})``, nearly myopic and nearly
    uniform unless rewards grow to hundreds, i.e. no longer MaxEnt planning over the
    12-step horizon, while a gamma below 1 leaves the ablation a real change (gamma = 1 is
    the exact path likelihood, which ``extended`` uses)."""
    learning_rate: float = 0.001
    """Adam step size (paper: 0.001)."""
    weight_decay: float = 0.0
    """Adam L2 weight decay (the prior log P(theta) of the MaxEnt objective)."""
    batch_size: int = 32
    """Windows per mini-batch (paper appendix: 32)."""
    epochs: int = 50
    """Most epochs (paper appendix: 50, with early stopping)."""
    patience: int = 3
    """Stop after this many epochs without a lower validation loss (with ``early_stopping``)."""
    early_stopping: bool = True
    """True: stop after ``patience`` epochs without a lower validation loss and keep the
    weights of the lowest. False: train exactly ``epochs`` epochs and keep the last epoch's
    weights; the validation loss is still logged but chooses nothing, so the validation
    windows are only scored, and the epoch count itself is a setting chosen on validation
    (leave-one-scene-out validation, where stopping on the held-out scene would tune the
    net on the very windows that judge it)."""
    mirror: bool = False
    """Augment the training windows with their left-right mirror images in the agent frame
    (features and demonstrations flipped together, :func:`medirl.features.mirror_features`,
    :func:`medirl.lattice.mirror_path`): twice the training windows per epoch; the
    validation windows are not mirrored. (A rotation of the world is no augmentation here:
    the frame is heading-aligned, so every channel but the world-anchored ``scene`` map is
    unchanged by it.)"""

    def __post_init__(self) -> None:
        check(self.loss in LOSSES, "loss", f"allowed {list(LOSSES)}, got {self.loss!r}")
        check(0.0 < self.gamma <= 1.0, "gamma", f"must lie in (0, 1], got {self.gamma}")
        check(self.learning_rate > 0, "learning_rate", f"must be > 0, got {self.learning_rate}")
        _at_least(self, weight_decay=0, batch_size=1, epochs=1, patience=1)

    @classmethod
    def from_dict(cls, d: dict, where: str = "train") -> "TrainConfig":
        return parse_config(cls, d, where)


@dataclass(frozen=True)
class PredictConfig:
    """Forecasting settings."""

    n_samples: int = 20
    """Sampled forecasts per window (best-of-K metrics; the benchmark uses K = 20)."""
    timing: str = "expected_moves"
    """Timing model of the deterministic forecast (:mod:`medirl.predict` module docstring), one of
    :data:`TIMINGS`: ``expected_moves`` (along the expected path, arc = observed step × expected
    number of non-stay moves) or ``median`` (per step, the geometric median of the ``oversample``
    rollouts)."""

    oversample: int | None = 1000
    """Trajectories drawn per window before the reduction to ``n_samples`` (>= n_samples,
    None = n_samples: no oversampling; :attr:`draws` reads it;
    :mod:`medirl.sampling`). Set in ``base`` so that every variant and the ``cv_sampled``
    baseline share one sampler."""
    reduction: str = "kmeans"
    """How the draws become the K forecasts: ``none`` (the first K draws, raw rollouts)
    or ``kmeans`` (the member-mean trajectories of K - 1 clusters of the endpoints, plus the
    deterministic forecast; :mod:`medirl.sampling`)."""
    kde_samples: int = 2000
    """Draws per window of the KDE-NLL (:mod:`medirl.kde`): trajectories from the model's own
    distribution, not reduced; the first ``oversample`` of them are also the ones reduced."""
    cv_blend: float | Literal["fit"] = 0.0
    """Weight ``w`` in [0, 1] of constant velocity in the deterministic forecast,
    ``(1 - w) · policy forecast + w · constant velocity`` per step (:mod:`medirl.predict`);
    0 = the policy's forecast alone, 1 = exactly the ``cv`` baseline. Forecast only: training
    and the sampled forecasts are unchanged (the blend is the K-means set's deterministic member).
    ``fit``: each run fits ``w`` after training on its own validation windows, the weight of
    :data:`medirl.blend.GRID` with the lowest validation ADE (ties: the smaller weight), records it
    in its ``model.json`` (``cv_blend_fit``) and forecasts its test windows with it (:mod:`medirl.blend`)."""
    deterministic_from: tuple[str, ...] = ()
    """Other ablations entries whose networks may give this entry's deterministic forecast: each run
    compares its own deterministic forecast with theirs (same seed, same cell) on its validation
    windows and forecasts its test windows with the lowest, if that is at least
    :data:`medirl.choice.MARGIN` below its own (:mod:`medirl.choice`); the sampled forecasts stay its
    own network's. Empty = its own network's forecast, always."""

    def __post_init__(self) -> None:
        _at_least(self, n_samples=1, kde_samples=3)
        check(self.timing in TIMINGS, "timing", f"allowed {list(TIMINGS)}, got {self.timing!r}")
        check(self.oversample is None or self.oversample >= self.n_samples, "oversample",
              f"must be >= n_samples ({self.n_samples}), got {self.oversample}")
        check(self.reduction in REDUCTIONS, "reduction", f"allowed {list(REDUCTIONS)}, got {self.reduction!r}")
        check(self.cv_blend == FIT or 0.0 <= self.cv_blend <= 1.0, "cv_blend",
              f"must be in [0, 1] or {FIT!r}, got {self.cv_blend!r}")
        check(len(self.deterministic_from) == len(set(self.deterministic_from)), "deterministic_from",
              f"duplicates in {list(self.deterministic_from)}")

    @property
    def fits_cv_blend(self) -> bool:
        """True when ``cv_blend`` is fitted per run on its validation windows (``cv_blend: fit``)."""
        return self.cv_blend == FIT

    @property
    def draws(self) -> int:
        """Trajectories drawn per window: ``oversample``, or ``n_samples`` when it is None."""
        return self.n_samples if self.oversample is None else self.oversample

    @property
    def sampler(self) -> dict:
        """The best-of-K and KDE-NLL sampler settings a stochastic baseline shares (:mod:`medirl.scoring`)."""
        return {"n_samples": self.n_samples, "draws": self.draws, "reduction": self.reduction,
                "kde_samples": self.kde_samples}

    @classmethod
    def from_dict(cls, d: dict, where: str = "predict") -> "PredictConfig":
        return parse_config(cls, d, where)
