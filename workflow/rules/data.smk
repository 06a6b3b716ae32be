"""Data: fetch and verify the published files, cut and cache the windows, draw each cell's subset."""


# Runs where the network is (the submit host on a cluster).
localrules:
    fetch_data,


rule fetch_data:
    """Copy the dataset from the local mirror (config data_mirror / env
    MEDIRL_DATA_MIRROR) or download it from its public source, verify every
    file's SHA-256, and write the verified checksums (sha256sum format)."""
    output:
        checksums=DATASET.checksums(),
    params:
        # What the fetched files are (their checksums), not how they are parsed: a
        # re-fetch rewrites the checksum file and so re-runs everything downstream.
        files=lambda w: dataset_files(w.dataset),
        data_dir=config["data_dir"],
    log:
        DATASET.log("fetch_data"),
    benchmark:
        DATASET.benchmark("fetch_data")
    threads: 1
    resources:
        mem_mb=500,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/fetch_data.py"


rule prepare_windows:
    """Cut one split's train/val/test windows (8 observed + 12 future) and cache them."""
    input:
        checksums=DATASET.checksums(),
    output:
        windows=SPLIT.windows_npz(),
    params:
        dataset=lambda w: split_entry(w.dataset, w.split),
        data_dir=config["data_dir"],
    log:
        SPLIT.log("prepare_windows"),
    benchmark:
        SPLIT.benchmark("prepare_windows")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/prepare_windows.py"


rule draw:
    """Draw one cell's windows: the subset's train/val/test counts, reproducibly from
    the seed (medirl.data.select_subset). Every method of the cell reads this file."""
    input:
        windows=SPLIT.windows_npz(),
    output:
        draw=CELL.draw_npz(),
    params:
        subset=subset_sizes,
    log:
        CELL.log("draw"),
    benchmark:
        CELL.benchmark("draw")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=15,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/draw.py"
