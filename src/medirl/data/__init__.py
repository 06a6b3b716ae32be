"""Data layer: config-driven loaders, Social-GAN windows, splits, subsets, fetch + verify, cache.

Public API (``docs/DESIGN.md``)::

    Windows, SplitData                       # window container, train/val/test triple
    DatasetConfig, SubsetConfig, load_datasets
    load_split(dataset_cfg, split_name, data_dir, cache_dir=None, log=print) -> SplitData
    select_subset(split_data, subset_cfg, seed) -> SplitData
    fetch_dataset(entry, data_dir, mirror=None, log=print) -> {path: sha256}
    resolve_mirror(config_value) -> Path | None
"""

from .config import DatasetConfig, load_datasets
from .fetch import DataFetchError, fetch_dataset, resolve_mirror
from .loaders import DataValidationError
from .splits import load_split
from .subsets import SubsetConfig, select_subset
from .windows import SplitData, Windows

__all__ = [
    "DataFetchError", "DataValidationError", "DatasetConfig", "SplitData", "SubsetConfig", "Windows",
    "fetch_dataset", "load_datasets", "load_split", "resolve_mirror", "select_subset",
]
