"""MEDIRL models: train one variant on one subset and seed, then evaluate it."""


rule train:
    """Train the reward network of one variant (MaxEnt deep IRL or the mse ablation)."""
    input:
        windows="resources/windows/{dataset}/{split}.npz",
    output:
        model="results/train/{dataset}/{split}/{subset}/{variant}/seed{seed}/model.pt",
        metadata="results/train/{dataset}/{split}/{subset}/{variant}/seed{seed}/model.json",
        losses="results/train/{dataset}/{split}/{subset}/{variant}/seed{seed}/losses.csv",
    params:
        # Only this variant's resolved flat settings, so adding or editing another
        # ablation entry leaves this job's results valid.
        settings=lambda w: VARIANT_SETTINGS[w.variant],
        subset=lambda w: SUBSETS[w.subset],
    log:
        "logs/train/{dataset}/{split}/{subset}/{variant}/seed{seed}.log",
    benchmark:
        "benchmarks/train/{dataset}/{split}/{subset}/{variant}/seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=120,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/train.py"


rule evaluate:
    """Forecast the subset's test windows from the learned reward; per-window errors."""
    input:
        windows="resources/windows/{dataset}/{split}.npz",
        model=rules.train.output.model,
        metadata=rules.train.output.metadata,
    output:
        errors="results/eval/{dataset}/{split}/{subset}/{variant}/seed{seed}.csv",
    params:
        subset=lambda w: SUBSETS[w.subset],
    log:
        "logs/evaluate/{dataset}/{split}/{subset}/{variant}/seed{seed}.log",
    benchmark:
        "benchmarks/evaluate/{dataset}/{split}/{subset}/{variant}/seed{seed}.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/evaluate.py"
