"""Baselines (medirl.study.BASELINES) on the models' test windows."""


rule baseline:
    """Score every baseline on the cell's test windows (rule draw), one file each (the
    draw depends on the seed, so every seed has its own baseline rows to pair with)."""
    input:
        draw=CELL.draw_npz(),
    output:
        **{method: CELL.run(method).eval_csv() for method in STUDY.baselines},
    params:
        sampler=lambda w: STUDY.sampler,
    log:
        CELL.log("baseline"),
    benchmark:
        CELL.benchmark("baseline")
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/baseline.py"
