"""Job script of rule baseline: one baseline entry (config ``baselines``) on one subset draw.

The baselines see exactly the test windows the models of the same subset and
seed are scored on (the cell's draw, rule draw); a stochastic one is fitted, if at
all, on the draw's training windows only.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/baseline.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.baselines import BaselineSpec
from medirl.data.windows import SplitData, file_identity
from medirl.layout import Cell
from medirl.metrics import forecast_errors
from medirl.scoring import baseline_forecast

if "snakemake" not in globals():
    snakemake = mock_snakemake(
        "baseline", dataset="thor_magni", split="scenario5", subset="seed_scale", baseline="cvm_s", seed="0"
    )

with job_logging(snakemake):
    w = snakemake.wildcards
    name, job, cell = w.baseline, snakemake.params.job, Cell(w.dataset, w.split, w.subset, int(w.seed))
    data = SplitData.load(snakemake.input.draw, identity=file_identity(cell))
    entry = BaselineSpec.from_dict(job["entry"], where=f"baselines.{name}")
    forecast, fitted = baseline_forecast(entry, data.train, data.test, job["sampler"], cell.seed)
    if fitted is not None:
        print(f"{name}: {fitted} (fitted on {len(data.train)} training windows where the kind fits)")
    errors = forecast_errors(forecast, data.test)
    errors.to_csv(snakemake.output[0], index=False)
    print(f"{name}: {len(errors)} windows, ADE {errors['ade'].mean():.3f} m, FDE {errors['fde'].mean():.3f} m, "
          f"best-of-K raw {errors['ade_best20_raw'].mean():.3f} / {errors['fde_best20_raw'].mean():.3f} m, "
          f"KDE-NLL {errors['kde_nll'].mean():.3f}")
