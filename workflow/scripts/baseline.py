"""Job script of rule baseline: every baseline (``medirl.study.BASELINES``) on one subset draw.

The baselines see exactly the test windows the models of the same subset and
seed are scored on (the cell's draw, rule draw).

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/baseline.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.data.windows import SplitData
from medirl.metrics import per_window_errors
from medirl.study import BASELINES

if "snakemake" not in globals():
    snakemake = mock_snakemake(
        "baseline", dataset="thor_magni", split="scenario5", subset="seed_scale", seed="0"
    )

with job_logging(snakemake):
    data = SplitData.load(snakemake.input.draw)
    test = data.test
    # Forecasts and metrics are on the ground plane (x, y); z is never forecast.
    obs, fut = test.obs[..., :2], test.fut[..., :2]
    sampler = snakemake.params.sampler  # the reference variant's: every method shares one sampler
    for method, baseline in BASELINES.items():
        samples = None
        if baseline.sample is not None:  # fitted on this draw's training windows only
            samples, fitted = baseline.sample(data.train, test, sampler["n_samples"], sampler["draws"],
                                              sampler["reduction"], int(snakemake.wildcards.seed))
            print(f"{method}: fitted on {len(data.train)} training windows: {fitted}")
        errors = per_window_errors(baseline.forecast(obs, horizon=fut.shape[1]), fut, samples=samples,
                                   window_id=test.window_id)
        errors.to_csv(snakemake.output[method], index=False)
        print(f"{method}: {len(errors)} windows, ADE {errors['ade'].mean():.3f} m, FDE {errors['fde'].mean():.3f} m")
