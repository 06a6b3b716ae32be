"""The report's provenance: code version, packages, machine, data checksums and job run times.

:func:`collect_provenance` gathers it as a JSON-able dict; the page prints it as is.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import subprocess
from collections.abc import Iterable, Mapping
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import pandas as pd

#: Distributions whose installed version the provenance lists.
PACKAGES = ("medirl", "snakemake", "torch", "numpy", "pandas", "scipy", "matplotlib", "seaborn", "jinja2", "pyyaml")


def collect_provenance(config: Mapping, repo_dir: str | os.PathLike = ".",
                       checksum_files: Iterable[str | os.PathLike] = (),
                       benchmark_files: Iterable[str | os.PathLike] = ()) -> dict:
    """Everything the provenance section prints, as a JSON-able dict.

    ``checksum_files`` are ``sha256sum``-format files ("<hex>  <path>" per line);
    ``benchmark_files`` are Snakemake ``benchmark:`` TSVs (columns ``s``, ``max_rss``...).
    The git commit is read with ``git rev-parse`` (read-only); without git it says so.
    """
    def git(*args: str) -> str | None:
        try:
            return subprocess.run(["git", "-C", str(repo_dir), *args], check=True, capture_output=True,
                                  text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = "not installed"
    checksums = {}
    for f in checksum_files:
        for n, line in enumerate(Path(f).read_text().splitlines(), 1):
            if not line.strip():
                continue
            digest, _, name = line.strip().partition("  ")
            if len(digest) != 64 or not name:
                raise ValueError(f"{f}, line {n}: expected '<sha256>  <path>'")
            checksums[name.lstrip("*")] = digest
    run_times = []
    for f in benchmark_files:
        b = pd.read_csv(f, sep="\t")
        if "s" not in b.columns:
            raise ValueError(f"{f}: not a Snakemake benchmark file (no 's' column)")
        run_times.append({"job": str(Path(f).with_suffix("")), "seconds": float(b["s"].mean()),
                          "max_rss_mb": float(pd.to_numeric(b.get("max_rss"), errors="coerce").mean())
                          if "max_rss" in b else math.nan})
    status = git("status", "--porcelain")
    return {
        "git_commit": git("rev-parse", "HEAD") or "not a git checkout",
        "git_dirty": bool(status) if status is not None else None,
        "packages": packages,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count()},
        "data_checksums": checksums,
        "run_times": run_times,
        "config_sha256": hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
