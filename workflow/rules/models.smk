"""MEDIRL models: train one variant on one subset and seed, then evaluate it."""


rule train:
    """Train the reward network of one variant (MaxEnt deep IRL or the mse ablation)."""
    input:
        windows="resources/windows/{dataset}/{split}.npz",
    output:
        model=f"{MODEL_RUN.train_dir()}/model.pt",
        metadata=f"{MODEL_RUN.train_dir()}/model.json",
        losses=f"{MODEL_RUN.train_dir()}/losses.csv",
    params:
        # Only this variant's resolved flat settings, so adding or editing another
        # ablation entry leaves this job's results valid.
        settings=lambda w: STUDY.settings[w.variant],
        subset=subset_sizes,
    log:
        MODEL_RUN.log("train"),
    benchmark:
        MODEL_RUN.benchmark("train")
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
        errors=MODEL_RUN.eval_csv(),
    params:
        subset=subset_sizes,
    log:
        MODEL_RUN.log("evaluate"),
    benchmark:
        MODEL_RUN.benchmark("evaluate")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/evaluate.py"
