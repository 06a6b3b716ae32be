"""Baseline forecasters, vectorised over windows, on x, y only, and the baseline kinds of the config.

Each is scored on the very windows the learned models are scored on. A study's baselines
are config entries (``baselines: {name: {kind: ..., parameters}}``, :class:`BaselineSpec`);
the kinds are :data:`BASELINE_KINDS`: ``cv`` (constant velocity), ``linear`` (least-squares
line), ``cv_sampled`` (constant velocity with heading and speed noise fitted on the training
windows) and ``cvm_s`` (Schöller et al. 2020's sampled constant velocity). No torch here:
:mod:`medirl.study` reads the kinds to build the DAG.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from medirl.configuration import check, parse_config
from medirl.settings import HORIZON

if TYPE_CHECKING:
    from medirl.data.windows import Windows


def constant_velocity(obs: np.ndarray, horizon: int = HORIZON) -> np.ndarray:
    """Constant velocity: extrapolate the last observed displacement.

    ``pred[t] = obs[-1] + t · (obs[-1] − obs[-2])`` for t = 1..horizon. With the
    Social-GAN windows this reproduces the constant-velocity numbers measured on
    the shared ETH/UCY files (mean ADE/FDE 0.520/1.141 m).

    obs: (N, T_obs, D≥2) -> (N, horizon, 2).
    """
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    if xy.ndim != 3 or xy.shape[1] < 2:
        raise ValueError(f"constant_velocity: obs must be (N, T>=2, D), got shape {np.shape(obs)}")
    step = xy[:, -1] - xy[:, -2]
    t = np.arange(1, horizon + 1, dtype=np.float64)
    return xy[:, -1, None, :] + t[None, :, None] * step[:, None, :]


def linear_fit(obs: np.ndarray, horizon: int = HORIZON) -> np.ndarray:
    """Linear least squares: per window and axis fit ``p(t) = a + b t`` to the observed points, extrapolate.

    Observed samples sit at t = 0..T_obs−1 (in steps); the forecast is the line at
    t = T_obs..T_obs+horizon−1. The closed form (shared design matrix, one solve
    for all windows) is ``b = Σ(t−t̄)(p−p̄) / Σ(t−t̄)²``, ``a = p̄ − b t̄``.

    obs: (N, T_obs, D≥2) -> (N, horizon, 2).
    """
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    if xy.ndim != 3 or xy.shape[1] < 2:
        raise ValueError(f"linear_fit: obs must be (N, T>=2, D), got shape {np.shape(obs)}")
    n_obs = xy.shape[1]
    t = np.arange(n_obs, dtype=np.float64)
    tc = t - t.mean()
    mean = xy.mean(axis=1)  # (N, 2)
    slope = np.einsum("t,ntd->nd", tc, xy - mean[:, None, :]) / (tc @ tc)
    t_fut = np.arange(n_obs, n_obs + horizon, dtype=np.float64) - t.mean()
    return mean[:, None, :] + t_fut[None, :, None] * slope[:, None, :]


MIN_STEP = 0.05
"""Metres per step below which a window tells nothing about heading or speed noise (standing)."""
RATIO_CLIP = np.log(4.0)
"""|log speed ratio| clip in the noise fit: a pedestrian who stops or sprints is one draw, not a scale."""


@dataclass(frozen=True)
class CVNoise:
    """Noise levels of the stochastic constant-velocity baseline ``cv_sampled``."""

    heading_sd: float
    """Standard deviation (rad) of the heading offset, one draw per sampled trajectory."""
    speed_sd: float
    """Standard deviation of the log speed factor (log-normal, median 1), one draw per trajectory."""


def endpoint_noise(obs: np.ndarray, fut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window, the heading offset (rad) and log speed ratio that put constant velocity
    exactly on the observed endpoint: ``angle(fut_H - p_0) - angle(v)`` and
    ``log(|fut_H - p_0| / (H |v|))``, with ``v = p_0 - p_{-1}``. Windows whose last step or
    whose whole future displacement is shorter than :data:`MIN_STEP` (per step) give NaN."""
    xy, f = np.asarray(obs, dtype=np.float64)[..., :2], np.asarray(fut, dtype=np.float64)[..., :2]
    horizon = f.shape[1]
    v = xy[:, -1] - xy[:, -2]
    d = f[:, -1] - xy[:, -1]
    speed, travelled = np.linalg.norm(v, axis=1), np.linalg.norm(d, axis=1)
    valid = (speed >= MIN_STEP) & (travelled >= MIN_STEP * horizon)
    offset = np.arctan2(v[:, 0] * d[:, 1] - v[:, 1] * d[:, 0], (v * d).sum(axis=1))
    ratio = np.log(np.where(valid, travelled, 1.0) / np.where(valid, horizon * speed, 1.0))
    return np.where(valid, offset, np.nan), np.where(valid, ratio, np.nan)


MIN_FIT_WINDOWS = 2
"""Moving training windows :func:`fit_cv_noise` needs (one root mean square over at least two)."""


def fit_cv_noise(train_obs: np.ndarray, train_fut: np.ndarray) -> CVNoise:
    """Maximum-likelihood noise levels of ``cv_sampled`` from *training* windows.

    Under the model the endpoint of a draw is ``p_0 + H s R(theta) v`` with
    ``theta ~ N(0, heading_sd^2)`` and ``log s ~ N(0, speed_sd^2)``, so each training
    window's endpoint determines its ``(theta, log s)`` (:func:`endpoint_noise`) and the
    zero-mean Gaussian MLE of each is the root mean square over the windows. Standing
    pedestrians are left out (they carry no heading) and ``|log s|`` is clipped at
    :data:`RATIO_CLIP` so a few stops or track glitches cannot set the scale.
    """
    offset, ratio = endpoint_noise(train_obs, train_fut)
    valid = np.isfinite(offset)
    if valid.sum() < MIN_FIT_WINDOWS:
        raise ValueError(f"fit_cv_noise: {int(valid.sum())} moving training windows, need at least {MIN_FIT_WINDOWS}")
    heading_sd = float(np.sqrt(np.mean(offset[valid] ** 2)))
    speed_sd = float(np.sqrt(np.mean(np.clip(ratio[valid], -RATIO_CLIP, RATIO_CLIP) ** 2)))
    return CVNoise(heading_sd=heading_sd, speed_sd=speed_sd)


def cv_sampled_steps(obs: np.ndarray, noise: CVNoise, n_draws: int, seed: int | tuple[int, ...]) -> np.ndarray:
    """``(N, n_draws, 2)`` per-step displacements of constant-velocity draws: the last observed displacement
    ``v = p_0 - p_{-1}`` turned by ``N(0, heading_sd^2)`` and scaled by the log-normal ``exp(N(0, speed_sd^2))``,
    one of each per draw, from ``seed``. Draw i's trajectory is :func:`straight_lines`' ``p_0 + t step_i``."""
    xy = np.asarray(obs, dtype=np.float64)[..., :2]
    v = xy[:, -1] - xy[:, -2]
    rng = np.random.default_rng(seed)
    theta = rng.normal(0.0, noise.heading_sd, (len(xy), n_draws))
    factor = np.exp(rng.normal(0.0, noise.speed_sd, (len(xy), n_draws)))
    cos, sin = np.cos(theta) * factor, np.sin(theta) * factor
    return np.stack([cos * v[:, None, 0] - sin * v[:, None, 1], sin * v[:, None, 0] + cos * v[:, None, 1]], axis=-1)


def straight_lines(origin: np.ndarray, steps: np.ndarray, horizon: int = HORIZON) -> np.ndarray:
    """``(N, M, horizon, 2)`` trajectories ``p_t = origin + t step`` (t = 1..horizon) of ``origin`` ``(N, 2)``
    and per-step displacements ``steps`` ``(N, M, 2)``: each coordinate ``step t`` then ``+ origin``, the
    operations :func:`medirl.kde.kde_nll_of_lines` and :func:`medirl.sampling.reduce_straight_lines` repeat."""
    t = np.arange(1, horizon + 1, dtype=np.float64)
    out = np.empty((*steps.shape[:2], horizon, 2))
    # A coordinate at a time: the broadcasts' inner loops run over the H steps, not over the two coordinates.
    for axis in range(2):
        np.multiply(steps[..., axis, None], t, out=out[..., axis])
        out[..., axis] += origin[:, None, None, axis]
    return out


def cv_sampled(train: "Windows", test: "Windows", n_draws: int, seed: int | tuple[int, ...],
               spec: "BaselineSpec") -> tuple[np.ndarray, CVNoise]:
    """``n_draws`` draws per test window of the stochastic constant-velocity baseline (their per-step
    displacements, :func:`cv_sampled_steps`), and its noise.

    The noise levels are fitted on ``train`` only (:func:`fit_cv_noise`); the draws go through
    the same reduction as the MEDIRL variants' rollouts (:mod:`medirl.scoring`), so a
    best-of-K comparison compares models, not samplers.
    """
    noise = fit_cv_noise(train.obs, train.fut)
    return cv_sampled_steps(test.obs, noise, n_draws, seed), noise


def cvm_s(train: "Windows", test: "Windows", n_draws: int, seed: int | tuple[int, ...],
          spec: "BaselineSpec") -> tuple[np.ndarray, CVNoise]:
    """CVM-S (Schöller, Aravantinos, Lay & Knoll, RA-L 2020): ``n_draws`` draws per test window,
    each the last observed displacement rotated by one angle ``theta ~ N(0, heading_sd_deg^2)``
    and kept at that speed for the whole horizon: ``p_t = p_0 + t R(theta) v`` (their per-step
    displacements ``R(theta) v``). Nothing is fitted (``train`` is unused); the noise is
    :func:`cv_sampled_steps`' with no speed noise."""
    noise = CVNoise(heading_sd=math.radians(spec.heading_sd_deg), speed_sd=0.0)
    return cv_sampled_steps(test.obs, noise, n_draws, seed), noise


@dataclass(frozen=True)
class BaselineKind:
    """What a baseline kind forecasts and how the report names it."""

    forecast: Callable
    """``forecast(obs (N, T_obs, D), horizon) -> (N, horizon, 2)``: the deterministic forecast (ADE/FDE)."""
    label: str
    """Display name in the report."""
    draws: Callable | None = None
    """``draws(train, test, n_draws, seed, spec) -> (steps (N, n_draws, 2), fitted)`` for a stochastic kind
    (fitted on ``train`` only, if at all), None for a deterministic one: every draw moves by a constant
    displacement per step from the last observed position (:func:`straight_lines`)."""
    reduction: str | None = None
    """The kind's own reduction of its draws to K (``none``: raw draws, as CVM-S is defined);
    None: the study's shared sampler (``base: reduction``)."""
    parameters: tuple[str, ...] = ()
    """The :class:`BaselineSpec` fields this kind takes besides ``kind``."""
    min_train: int = 0
    """Training windows the kind is fitted on at the least (a subset drawing fewer is refused with the grid)."""


BASELINE_KINDS: Mapping[str, BaselineKind] = MappingProxyType({
    "cv": BaselineKind(constant_velocity, "Constant velocity"),
    "linear": BaselineKind(linear_fit, "Linear extrapolation"),
    "cv_sampled": BaselineKind(constant_velocity, "Stochastic constant velocity", draws=cv_sampled,
                               min_train=MIN_FIT_WINDOWS),
    "cvm_s": BaselineKind(constant_velocity, "CVM-S (Schöller et al. 2020)", draws=cvm_s, reduction="none",
                          parameters=("heading_sd_deg",)),
})
"""Baseline kind (config ``baselines.<name>.kind``) -> :class:`BaselineKind`."""


@dataclass(frozen=True)
class BaselineSpec:
    """One baseline entry (config ``baselines.<name>``): a kind and its parameters."""

    kind: str
    """One of :data:`BASELINE_KINDS`."""
    heading_sd_deg: float = 25.0
    """``cvm_s`` only: standard deviation (degrees) of the heading rotation per draw (Schöller et al.: 25)."""

    def __post_init__(self) -> None:
        check(self.kind in BASELINE_KINDS, "kind", f"allowed {list(BASELINE_KINDS)}, got {self.kind!r}")
        check(self.heading_sd_deg > 0, "heading_sd_deg", f"must be > 0, got {self.heading_sd_deg}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "baselines") -> "BaselineSpec":
        """Parse an entry; a missing kind, an unknown key or a parameter the kind does not take is an
        error naming ``where.key``."""
        if "kind" not in d:
            raise ValueError(f"{where}.kind: missing; allowed {list(BASELINE_KINDS)}")
        kind = BASELINE_KINDS.get(d["kind"])
        for key in d:
            if kind is not None and key != "kind" and key in {f.name for f in fields(cls)} \
                    and key not in kind.parameters:
                raise ValueError(f"{where}.{key}: kind {d['kind']!r} takes no {key!r} (takes {list(kind.parameters)})")
        return parse_config(cls, d, where)

    def to_dict(self) -> dict[str, Any]:
        """The entry as the config gives it: the kind and the parameters it takes."""
        return {"kind": self.kind, **{p: getattr(self, p) for p in BASELINE_KINDS[self.kind].parameters}}

    @property
    def kind_spec(self) -> BaselineKind:
        """The kind's forecaster, draws and label."""
        return BASELINE_KINDS[self.kind]

    @property
    def sampled(self) -> bool:
        """True for a stochastic kind (best-of-K and KDE-NLL columns)."""
        return self.kind_spec.draws is not None
