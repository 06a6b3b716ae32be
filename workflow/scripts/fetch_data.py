"""Job script of rule fetch_data: make one dataset's published files present and verified.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/fetch_data.py``.
"""

from pathlib import Path

from _helpers import job_logging, mock_snakemake
from medirl.data.fetch import fetch_dataset, resolve_mirror
from medirl.study import Study

if "snakemake" not in globals():
    snakemake = mock_snakemake("fetch_data", dataset="thor_magni")

with job_logging(snakemake):
    name = snakemake.wildcards.dataset
    dataset = Study.dataset_config(snakemake.config, name)
    mirror = resolve_mirror(snakemake.config.get("data_mirror"))
    print(f"{dataset.name}: source {mirror or 'public URLs'}")
    checksums = fetch_dataset(dataset, snakemake.params.data_dir, mirror=mirror)
    # sha256sum format, paths relative to the data dir: `sha256sum -c` re-checks it there.
    lines = [f"{sha}  {path}\n" for path, sha in sorted(checksums.items())]
    Path(snakemake.output.checksums).write_text("".join(lines))
    print(f"{dataset.name}: {len(lines)} file(s) verified")
