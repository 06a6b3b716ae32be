"""Job script of rule draw: one cell's windows, its subset's draw for its seed.

Every method of the cell (the baselines and each model) reads this small file,
so every comparison is paired and no job has to load and decompress the whole
split (about 1 s for an ETH/UCY split, which has up to 30 000 training windows).

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/draw.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.data.subsets import SubsetConfig, select_subset
from medirl.data.windows import SplitData, file_identity
from medirl.layout import Cell, SplitKey

if "snakemake" not in globals():
    snakemake = mock_snakemake("draw", dataset="thor_magni", split="scenario5", subset="seed_scale", seed="0")

with job_logging(snakemake):
    w = snakemake.wildcards
    subset = SubsetConfig.from_dict(snakemake.params.subset, where=f"subsets.{w.subset}")
    split = SplitData.load(snakemake.input.windows, identity=file_identity(SplitKey(w.dataset, w.split)))
    draw = select_subset(split, subset, int(w.seed))
    draw.save(snakemake.output.draw, identity=file_identity(Cell(w.dataset, w.split, w.subset, int(w.seed))))
    print(f"{w.dataset}/{w.split}/{w.subset}/seed{w.seed}: "
          + ", ".join(f"{len(part)} {name}" for name, part in draw.items()) + " windows")
