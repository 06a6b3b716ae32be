"""Job script of rule evaluate: forecast one model's test windows, per-window errors.

The test windows are the same ``select_subset`` draw (subset, seed) that the
baselines of this cell are scored on, so every comparison is paired.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/evaluate.py``.
"""

from _helpers import job_device, job_logging, mock_snakemake, subset_draw
from medirl.metrics import per_window_errors
from medirl.predict import forecast
from medirl.train import load_checkpoint

if "snakemake" not in globals():
    snakemake = mock_snakemake(
        "evaluate", dataset="thor_magni", split="scenario5", subset="seed_scale", variant="original", seed="0"
    )

with job_logging(snakemake):
    w = snakemake.wildcards
    seed = int(w.seed)
    device = job_device(snakemake)
    test = subset_draw(snakemake).test
    net, variant, _metadata = load_checkpoint(snakemake.input.model, snakemake.input.metadata, device)
    result = forecast(net, variant, test, seed, device)
    errors = per_window_errors(
        result.mean,
        test.fut[..., :2],
        samples=result.samples,
        move_accuracy=result.move_accuracy,
        window_id=test.window_id,
    )
    errors.to_csv(snakemake.output.errors, index=False)
    print(f"{len(errors)} windows: ADE {errors['ade'].mean():.3f} m, FDE {errors['fde'].mean():.3f} m, "
          f"best-of-{variant.predict.n_samples} ADE {errors['ade_best20'].mean():.3f} m, "
          f"accuracy {errors['accuracy'].mean():.3f}")
