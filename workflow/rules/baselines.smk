"""Baselines: constant velocity and linear extrapolation on the models' test windows."""


rule baseline:
    """Score both baselines on the subset's test windows (the subset depends on the
    seed, so every seed has its own baseline rows to pair with)."""
    input:
        windows="resources/windows/{dataset}/{split}.npz",
    output:
        cv="results/eval/{dataset}/{split}/{subset}/cv/seed{seed}.csv",
        linear="results/eval/{dataset}/{split}/{subset}/linear/seed{seed}.csv",
    params:
        subset=lambda w: SUBSETS[w.subset],
    log:
        "logs/baseline/{dataset}/{split}/{subset}/seed{seed}.log",
    benchmark:
        "benchmarks/baseline/{dataset}/{split}/{subset}/seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/baseline.py"
