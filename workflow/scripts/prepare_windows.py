"""Job script of rule prepare_windows: cut and cache one split's train/val/test windows.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/prepare_windows.py``.
"""

from pathlib import Path

from _helpers import job_logging, mock_snakemake
from medirl.data.config import DatasetConfig
from medirl.data.splits import load_split
from medirl.layout import WINDOWS_ROOT

if "snakemake" not in globals():
    snakemake = mock_snakemake("prepare_windows", dataset="thor_magni", split="scenario5")

with job_logging(snakemake):
    w = snakemake.wildcards
    dataset = DatasetConfig.from_dict(snakemake.params.dataset, where=f"datasets.{w.dataset}", name=w.dataset)
    # The rule's output is the data layer's own cache file (medirl.layout.SplitKey.windows_npz,
    # with its cache key), so `python -m medirl` reuses what the workflow built.
    out = Path(snakemake.output.windows)
    load_split(dataset, w.split, snakemake.params.data_dir, cache_dir=WINDOWS_ROOT)
    if not out.is_file():
        raise RuntimeError(f"load_split did not write the cache file {out}")
