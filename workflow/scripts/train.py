"""Job script of rule train: one variant on one subset draw and seed.

Writes the state dict (model.pt), its metadata (model.json: the variant as run on
these data, feature channels, seed, run identity) and the per-epoch losses (losses.csv).

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/train.py``.
"""

import pandas as pd

from _helpers import job_device, job_logging, mock_snakemake, subset_draw
from medirl.train import save_checkpoint, train_variant
from medirl.variant import resolve_variant

if "snakemake" not in globals():
    snakemake = mock_snakemake(
        "train", dataset="thor_magni", split="scenario5", subset="seed_scale", variant="original", seed="0"
    )

with job_logging(snakemake):
    w = snakemake.wildcards
    seed = int(w.seed)
    device = job_device(snakemake)
    data = subset_draw(snakemake)
    # params.settings is the variant's merged flat settings (base + overrides); the
    # height z is used where the data has it (the 3-D state becomes 2-D without z).
    variant = resolve_variant(snakemake.params.settings, {}, where=f"ablations.{w.variant}")
    variant = variant.for_data(data.train.has_z)
    print(f"{w.dataset}/{w.split}/{w.subset}/{w.variant}/seed{seed}: "
          f"{len(data.train)} train, {len(data.val)} val windows on {device}")
    result = train_variant(data.train, data.val, variant, seed, device, progress=print)
    result.metadata.update(dataset=w.dataset, split=w.split, subset=w.subset, variant_name=w.variant)
    save_checkpoint(result, snakemake.output.model, snakemake.output.metadata)
    pd.DataFrame(result.history, columns=["epoch", "train_loss", "val_loss"]).to_csv(
        snakemake.output.losses, index=False
    )
