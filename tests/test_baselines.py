"""Baselines on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from factories import make_windows
from medirl.baselines import BaselineSpec, constant_velocity, cvm_s, fit_cv_noise, linear_fit, straight_lines
from medirl.metrics import best_of_k
from medirl.scoring import baseline_forecast
from medirl.study import BASELINES


def test_constant_velocity_extrapolates_last_displacement():
    # accelerating walker: the forecast uses only the last step (2, -1)
    obs = np.array([[[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [6, 1], [8, 0]]], dtype=float)
    pred = constant_velocity(obs, horizon=3)
    np.testing.assert_array_equal(pred, [[[10, -1], [12, -2], [14, -3]]])


def test_constant_velocity_ignores_z_and_returns_xy():
    obs = np.zeros((2, 8, 3))
    obs[..., 0] = np.arange(8) * 0.5
    obs[..., 2] = 1.8
    pred = constant_velocity(obs)
    assert pred.shape == (2, 12, 2)
    np.testing.assert_allclose(pred[0, :, 0], 3.5 + 0.5 * np.arange(1, 13))


def test_linear_fit_exact_on_a_line_and_least_squares_otherwise():
    t = np.arange(8.0)
    line = np.stack([1 + 0.4 * t, -2 + 0.1 * t], -1)[None]
    np.testing.assert_allclose(linear_fit(line, 12)[0, :, 0], 1 + 0.4 * np.arange(8, 20))
    # hand case: y = 0,0,0,0,0,0,0,8 -> slope 8*(7-3.5)/42 = 2/3, mean 1 -> y(8) = 1 + 2/3*4.5 = 4
    obs = np.zeros((1, 8, 2))
    obs[0, 7, 1] = 8
    assert linear_fit(obs, 1)[0, 0, 1] == pytest.approx(4.0)


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (3, 8, 2), elements=st.floats(-50, 50)))
def test_linear_fit_matches_polyfit(obs):
    pred = linear_fit(obs, 12)
    t = np.arange(8)
    for i in range(3):
        for d in range(2):
            coef = np.polyfit(t, obs[i, :, d], 1)
            np.testing.assert_allclose(pred[i, :, d], np.polyval(coef, np.arange(8, 20)), atol=1e-7)


def test_registry_and_shape_errors():
    assert {name: b.kind_spec.forecast for name, b in BASELINES.items()} == {
        "cv": constant_velocity, "linear": linear_fit, "cv_sampled": constant_velocity, "cvm_s": constant_velocity}
    assert [name for name, b in BASELINES.items() if b.sampled] == ["cv_sampled", "cvm_s"]
    with pytest.raises(ValueError, match="obs must be"):
        constant_velocity(np.zeros((8, 2)))


def test_baseline_spec_checks_kind_and_parameters():
    assert BaselineSpec.from_dict({"kind": "cvm_s", "heading_sd_deg": 10}).heading_sd_deg == 10
    assert BaselineSpec.from_dict({"kind": "cvm_s"}).to_dict() == {"kind": "cvm_s", "heading_sd_deg": 25.0}
    assert BaselineSpec.from_dict({"kind": "cv"}).to_dict() == {"kind": "cv"}
    with pytest.raises(ValueError, match=r"baselines\.x\.kind: missing"):
        BaselineSpec.from_dict({}, where="baselines.x")
    with pytest.raises(ValueError, match=r"baselines\.x\.kind: allowed"):
        BaselineSpec.from_dict({"kind": "kalman"}, where="baselines.x")
    with pytest.raises(ValueError, match=r"baselines\.x\.heading_sd_deg: kind 'cv' takes no"):
        BaselineSpec.from_dict({"kind": "cv", "heading_sd_deg": 5}, where="baselines.x")
    with pytest.raises(ValueError, match=r"baselines\.x\.speed: unknown key"):
        BaselineSpec.from_dict({"kind": "cvm_s", "speed": 5}, where="baselines.x")
    with pytest.raises(ValueError, match=r"heading_sd_deg: must be > 0"):
        BaselineSpec.from_dict({"kind": "cvm_s", "heading_sd_deg": 0})


def test_cvm_s_hand_case():
    """A walker at 1 m/step along +x: every CVM-S draw keeps the speed (|p_t - p_0| = t), its heading
    is one N(0, 25 deg) angle per draw (recovered from the draws' spread), and for a future that turns
    by exactly 30 deg the per-agent best-of-K FDE is 12 * 2 sin(|theta* - 30 deg| / 2) for the draw
    theta* nearest 30 deg, the best ADE that draw's mean chord."""
    obs = np.stack([np.arange(8.0), np.zeros(8)], axis=-1)[None]
    turn = np.deg2rad(30)
    t = np.arange(1, 13)
    fut = obs[:, -1, None, :] + t[None, :, None] * np.array([np.cos(turn), np.sin(turn)])
    windows = make_windows(list(np.concatenate([obs, fut], axis=1)))
    spec = BaselineSpec("cvm_s")
    steps, _ = cvm_s(windows, windows, 20, 0, spec)
    assert steps.shape == (1, 20, 2)
    draws = straight_lines(obs[:, -1], steps)
    assert draws.shape == (1, 20, 12, 2)
    offset = draws - obs[:, -1, None, None, :]
    np.testing.assert_allclose(np.linalg.norm(offset, axis=-1), np.broadcast_to(t, (1, 20, 12)), atol=1e-12)
    theta = np.arctan2(offset[0, :, 0, 1], offset[0, :, 0, 0])
    np.testing.assert_allclose(theta, np.random.default_rng(0).normal(0, np.deg2rad(25), (1, 20))[0], atol=1e-12)
    chord = 2 * np.sin(np.abs(theta - turn) / 2)  # distance between unit vectors at angle |theta - turn|
    ade_b, fde_b = best_of_k(draws, windows.fut)
    assert fde_b[0] == pytest.approx(12 * chord.min()) and ade_b[0] == pytest.approx(6.5 * chord.min())
    wide = straight_lines(obs[:, -1], cvm_s(windows, windows, 4000, 1, BaselineSpec("cvm_s", heading_sd_deg=10))[0])
    spread = np.arctan2(wide[0, :, 0, 1] - obs[0, -1, 1], wide[0, :, 0, 0] - obs[0, -1, 0])
    assert np.rad2deg(spread.std()) == pytest.approx(10, rel=0.05)


def _straight_walkers(rng, n, heading_sd, speed_sd):
    """Windows walking straight at 1 m/step along +x, whose futures turn by a N(0, heading_sd)
    angle and change speed by a log-normal(speed_sd) factor: cv_sampled's own model."""
    obs = np.stack([np.arange(8.0), np.zeros(8)], axis=-1)[None].repeat(n, axis=0)
    theta = rng.normal(0, heading_sd, n)
    factor = np.exp(rng.normal(0, speed_sd, n))
    t = np.arange(1, 13)
    step = np.stack([np.cos(theta), np.sin(theta)], axis=-1) * factor[:, None]
    fut = obs[:, -1, None, :] + t[None, :, None] * step[:, None, :]
    return obs, fut


def test_fit_cv_noise_recovers_the_generating_noise_levels():
    obs, fut = _straight_walkers(np.random.default_rng(0), 4000, np.deg2rad(15), 0.25)
    noise = fit_cv_noise(obs, fut)
    assert np.rad2deg(noise.heading_sd) == pytest.approx(15, rel=0.05)
    assert noise.speed_sd == pytest.approx(0.25, rel=0.05)
    with pytest.raises(ValueError, match="moving training windows"):
        fit_cv_noise(np.zeros((3, 8, 2)), np.zeros((3, 12, 2)))


def test_cv_sampled_is_fitted_on_the_training_windows_only_and_seeded():
    rng = np.random.default_rng(1)
    calm = make_windows(list(np.concatenate(_straight_walkers(rng, 300, np.deg2rad(5), 0.05), axis=1)))
    wild = make_windows(list(np.concatenate(_straight_walkers(rng, 300, np.deg2rad(40), 0.5), axis=1)))
    sampler = {"n_samples": 5, "draws": 50, "reduction": "kmeans", "kde_samples": 60}
    fc, noise = baseline_forecast(BASELINES["cv_sampled"], calm, wild, sampler, seed=3)
    samples = fc.samples
    assert samples.shape == (300, 5, 12, 2) and fc.raw_samples.shape == (300, 5, 12, 2)
    assert np.isfinite(fc.kde_nll).all() and fc.kde_nll.shape == (300,)
    # The noise comes from the training set (calm), whatever the test set (wild) looks like.
    assert noise == fit_cv_noise(calm.obs, calm.fut)
    assert np.rad2deg(noise.heading_sd) < 8
    again, _ = baseline_forecast(BASELINES["cv_sampled"], calm, wild, sampler, seed=3)
    np.testing.assert_array_equal(samples, again.samples)
    np.testing.assert_array_equal(fc.kde_nll, again.kde_nll)
    other, _ = baseline_forecast(BASELINES["cv_sampled"], calm, wild, sampler, seed=4)
    assert not np.array_equal(samples, other.samples)
    # The first of the K is the deterministic forecast: constant velocity.
    np.testing.assert_allclose(samples[:, 0], constant_velocity(wild.obs))


def test_a_deterministic_baseline_job_scores_without_importing_torch(tmp_path):
    # The rule's own job script (workflow/scripts/baseline.py) run for cv and linear in a fresh
    # interpreter, as Snakemake would (a `snakemake` object in its globals): torch's import was
    # most of such a job's time (medirl.scoring's docstring); a stochastic kind does import it.
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    script = f"""
import runpy, sys
from types import SimpleNamespace
sys.path[:0] = [{str(root / 'workflow' / 'scripts')!r}, {str(root / 'tests')!r}]
import numpy as np
from factories import make_windows
from medirl.data.windows import SplitData, file_identity
from medirl.study import BASELINES, Cell
walkers = np.stack([np.arange(20.0), np.zeros(20)], axis=-1)
windows = make_windows([walkers, 0.5 * walkers])
draw = {str(tmp_path / 'draw.npz')!r}
SplitData(train=windows, val=windows, test=windows).save(draw, identity=file_identity(Cell("d", "s", "sub", 0)))
sampler = dict(n_samples=3, draws=10, reduction="none", kde_samples=10)
for name in ("cv", "linear", "cvm_s"):
    job = {{"entry": BASELINES[name].to_dict(), "sampler": sampler if BASELINES[name].sampled else {{}}}}
    snakemake = SimpleNamespace(input=SimpleNamespace(draw=draw), output=[f"{tmp_path}/{{name}}.csv"],
                                params=SimpleNamespace(job=job), wildcards=SimpleNamespace(dataset="d", split="s", subset="sub",
                                                                                   baseline=name, seed="0"),
                                log=[f"{tmp_path}/{{name}}.log"], rule="baseline")
    runpy.run_path({str(root / 'workflow' / 'scripts' / 'baseline.py')!r}, init_globals={{"snakemake": snakemake}})
    print(name, "torch" in sys.modules)
"""
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[:3] == ["cv False", "linear False", "cvm_s True"]
    assert all((tmp_path / f"{name}.csv").stat().st_size > 0 for name in ("cv", "linear", "cvm_s"))
