"""Baselines (config ``baselines``, medirl.study.Study.baselines) on the models' test windows."""


rule baseline:
    """Score one baseline entry on the cell's test windows (rule draw): one job per (cell,
    baseline), with only that entry (and, for a stochastic kind, the shared sampler) in its
    params, so adding an entry plans only its jobs (the draw depends on the seed, so every
    seed has its own baseline rows to pair with)."""
    input:
        draw=CELL.draw_npz(),
    output:
        BASELINE_RUN.eval_csv(),
    params:
        job=lambda w: STUDY.baseline_params(w.baseline),
    log:
        BASELINE_RUN.log("baseline"),
    benchmark:
        BASELINE_RUN.benchmark("baseline")
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/baseline.py"
