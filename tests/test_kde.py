"""KDE-NLL against scipy.stats.gaussian_kde (Trajectron++'s computation) and the Gaussian limit."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.stats import gaussian_kde, multivariate_normal

from medirl.baselines import straight_lines
from medirl.kde import LOG_DENSITY_FLOOR, MIN_BANDWIDTH, kde_nll, kde_nll_of_counts, kde_nll_of_lines

AGREEMENT = 0.005
"""Nats per window within which the KDE-NLL equals scipy's wherever scipy can score."""


def scipy_kde_nll(samples: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Trajectron++'s loop: per window and step a gaussian_kde, log-pdf clipped at -20, mean over steps, negated."""
    out = np.empty(len(samples))
    for n in range(len(samples)):
        steps = [max(float(gaussian_kde(samples[n, :, t].T).logpdf(truth[n, t])[0]), LOG_DENSITY_FLOOR)
                 for t in range(truth.shape[1])]
        out[n] = -np.mean(steps)
    return out


@pytest.mark.parametrize("n_draws", [5, 20, 2000])
def test_matches_scipy_gaussian_kde(n_draws):
    rng = np.random.default_rng(n_draws)
    n, steps = 40, 12  # more windows than one chunk
    spread = rng.uniform(0.3, 1.0, size=(n, 1, steps, 2)) * np.arange(1, steps + 1)[None, None, :, None]
    samples = rng.normal(size=(n, n_draws, steps, 2)) * spread + rng.normal(size=(n, 1, steps, 2))
    samples[..., 1] += 0.5 * samples[..., 0]  # correlated axes
    truth = samples.mean(axis=1) + rng.normal(size=(n, steps, 2)) * 0.5
    truth[0] += 50.0  # far away: every step at the -20 clip
    ours = kde_nll(samples, truth)
    np.testing.assert_allclose(ours, scipy_kde_nll(samples, truth), rtol=0, atol=1e-5)  # float32 sums
    assert ours[0] == pytest.approx(-LOG_DENSITY_FLOOR)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_narrow_kernels_are_scipys(dtype):
    """Draws far narrower across their axis than 1 cm, but not singular, tens of metres from the origin:
    elongated clouds (spread across a thousandth to a hundred-thousandth of the spread along) and lattice-like
    draws on three non-collinear cells, most on one (a kernel a few mm wide): scored as scipy does."""
    rng = np.random.default_rng(3)
    n, m, steps = 12, 2000, 2
    along = rng.normal(size=(n, m, steps))
    across = rng.normal(size=(n, m, steps)) * np.geomspace(1e-3, 1e-5, n)[:, None, None]
    angle = rng.uniform(0, np.pi, size=(n, 1, 1))
    samples = np.stack([np.cos(angle) * along - np.sin(angle) * across,
                        np.sin(angle) * along + np.cos(angle) * across], axis=-1) + 40.0
    lattice = np.zeros((3, m, steps, 2))
    lattice[..., 0] = 1.0
    lattice[0, :2, :] = [[0.0, 1.0]], [[1.0, 1.0]]
    lattice[1, :10, :] = [[0.0, 1.0]]
    lattice[1, 10:20, :] = [[1.0, -1.0]]
    lattice[2, :3, :] = [[0.0, 1.0]], [[1.0, 1.0]], [[1.0, -1.0]]
    samples = np.concatenate([samples, lattice]).astype(dtype)
    truth = samples[:, 0].astype(np.float64)  # on a draw, where a narrow kernel's density is high
    truth[-3:] = [1.0, 0.002]
    expected = scipy_kde_nll(samples.astype(np.float64), truth)
    assert (expected < -2).all()  # log-densities above 2: the truth within the narrow kernels
    np.testing.assert_allclose(kde_nll(samples, truth), expected, rtol=0, atol=AGREEMENT)


def test_approaches_the_gaussian_nll_as_the_sample_grows():
    """Draws from N(mu, S): the KDE is N(mu, (1 + f^2) S) in expectation, f = M^(-1/6) -> 0, so the
    KDE-NLL approaches the Gaussian's own NLL; its error shrinks with M."""
    rng = np.random.default_rng(0)
    mean, cov = np.array([1.0, -2.0]), np.array([[0.5, 0.2], [0.2, 0.3]])
    truth = np.array([[[1.4, -1.7]]])  # one window, one step
    exact = -multivariate_normal(mean, cov).logpdf(truth[0, 0])
    errors = []
    for m in (50, 500, 50000):
        draws = rng.multivariate_normal(mean, cov, size=m)[None, :, None, :]
        errors.append(abs(kde_nll(draws, truth)[0] - exact))
    assert errors[-1] < 0.03 and errors[-1] < errors[0]


def test_degenerate_draws_get_the_minimum_bandwidth():
    """All draws on one point (a standing pedestrian): scipy cannot (singular covariance); here the kernel is
    an isotropic Gaussian of MIN_BANDWIDTH, so the truth on the point scores -log N(0; 0, MIN_BANDWIDTH^2 I)."""
    samples = np.zeros((1, 10, 2, 2))
    truth = np.zeros((1, 2, 2))
    truth[0, 1] = [MIN_BANDWIDTH, 0.0]  # one bandwidth away at the second step
    on_point = np.log(2 * np.pi * MIN_BANDWIDTH ** 2)
    assert kde_nll(samples, truth)[0] == pytest.approx(on_point + 0.25)  # mean of 0 and 0.5 in the exponent


def test_collinear_draws_get_the_minimum_bandwidth_across_their_line():
    """Draws on a line (exactly singular, scipy cannot): the kernel is H + MIN_BANDWIDTH^2 I, H Scott's
    kernel of the draws along the line, so the truth off the line by one bandwidth loses half a nat per draw's
    kernel against the truth on it; draws half a millionth as wide across as along (numerically singular) alike."""
    rng = np.random.default_rng(2)
    m = 50
    along = rng.normal(size=m)
    direction, normal = np.array([0.6, 0.8]), np.array([-0.8, 0.6])
    line = along[:, None] * direction
    thin = line + rng.normal(size=(m, 1)) * 5e-7 * normal
    kernel = m ** (-1 / 3) * np.var(along, ddof=1) * np.outer(direction, direction) + MIN_BANDWIDTH ** 2 * np.eye(2)
    truth = np.array([0.3 * direction, 0.3 * direction + MIN_BANDWIDTH * normal])

    def expected(at):
        return -np.log(np.mean([multivariate_normal(x, kernel).pdf(at) for x in line]))

    for draws in (line, thin):
        ours = kde_nll(np.stack([draws, draws])[:, :, None], truth[:, None])
        np.testing.assert_allclose(ours, [expected(truth[0]), expected(truth[1])], rtol=1e-6)


def test_any_similarity_frame_gives_the_world_numbers():
    """Draws given in a per-window frame x -> o + s R x (a forecaster's lattice cells), with ``scale`` s:
    the same KDE-NLL as in metres, the minimum bandwidth included (the second window's draws are collinear)."""
    rng = np.random.default_rng(5)
    cells = rng.normal(size=(2, 50, 12, 2))
    cells[1, :, :, 1] = 0.0  # collinear: the minimum bandwidth applies across the line
    truth_cells = cells.mean(axis=1) + rng.normal(size=(2, 12, 2)) * 0.3
    scale, angle, origin = np.array([0.4, 0.05]), np.array([0.3, -2.0]), rng.normal(size=(2, 2)) * 10
    rot = np.stack([np.stack([np.cos(angle), -np.sin(angle)], -1), np.stack([np.sin(angle), np.cos(angle)], -1)], -2)

    def world(x):
        return origin[:, None, :] + scale[:, None, None] * np.einsum("nij,nkj->nki", rot, x.reshape(2, -1, 2))

    ours = kde_nll(cells, truth_cells, scale=scale)
    np.testing.assert_allclose(ours, kde_nll(world(cells).reshape(cells.shape), world(truth_cells).reshape(2, 12, 2)),
                               rtol=1e-5)
    with pytest.raises(ValueError, match="scale must be"):
        kde_nll(cells, truth_cells, scale=np.array([1.0, 0.0]))


def test_shape_checks():
    with pytest.raises(ValueError, match="at least 3"):
        kde_nll(np.zeros((1, 2, 12, 2)), np.zeros((1, 12, 2)))
    with pytest.raises(ValueError, match=r"truth \(N, T, 2\)"):
        kde_nll(np.zeros((1, 5, 12, 2)), np.zeros((1, 11, 2)))


def test_the_kde_of_counted_states_is_the_kde_of_the_draws_they_count():
    """A lattice forecaster's draws sit on a few states: the KDE over the states, each weighted by its
    draws, is the KDE over every draw (float32 kernel sums: to about 1e-6 nats), degenerate steps included."""
    rng = np.random.default_rng(4)
    points = rng.normal(size=(30, 2)) * [2.0, 0.5]
    states = rng.integers(0, 30, size=(3, 500, 12))
    states[1, :, :3] = 7  # every draw in one state for three steps: a singular kernel
    states[2, :, 5] = rng.integers(0, 2, 500)  # two states: collinear draws
    truth = rng.normal(size=(3, 12, 2))
    scale = np.array([0.3, 1.0, 2.5])
    counts = torch.zeros(3, 12, 30, dtype=torch.float64).scatter_add_(
        2, torch.from_numpy(states).transpose(1, 2), torch.ones(3, 12, 500, dtype=torch.float64))
    expected = kde_nll(points[states], truth, scale=scale)
    np.testing.assert_allclose(kde_nll_of_counts(counts, torch.from_numpy(points), truth, scale=scale), expected,
                               rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="same number of draws"):
        kde_nll_of_counts(counts[:, :, :29], torch.from_numpy(points[:29]), truth)


def test_the_kde_of_straight_line_draws_is_the_kde_of_their_trajectories():
    # 20 windows (more than one block), far from the origin, one of them standing (every draw at p_0:
    # the singular kernel) and one whose draws are collinear.
    rng = np.random.default_rng(5)
    origin = rng.uniform(-50, 50, (20, 2))
    steps = rng.normal(0, 0.4, (20, 300, 2))
    steps[3] = 0.0
    steps[7] = rng.normal(0, 0.4, (300, 1)) * np.array([0.6, 0.8])
    truth = origin[:, None] + np.arange(1, 13)[None, :, None] * rng.normal(0, 0.4, (20, 1, 2))
    np.testing.assert_array_equal(kde_nll_of_lines(origin, steps, truth), kde_nll(straight_lines(origin, steps), truth))
    with pytest.raises(ValueError, match="need origin"):
        kde_nll_of_lines(origin[:5], steps, truth)
    with pytest.raises(ValueError, match="at least 3"):
        kde_nll_of_lines(origin, steps[:, :2], truth)
