"""MEDIRL models: one job per run trains one variant on its cell's windows, then scores it."""

#: What every model job writes (paths from medirl.study.RunKey); model.pt only where kept.
MODEL_OUTPUTS = {
    "errors": MODEL_RUN.eval_csv(),
    "losses": f"{MODEL_RUN.train_dir()}/losses.csv",
    "metadata": f"{MODEL_RUN.train_dir()}/model.json",
}


rule model:
    """Train the reward network of one variant (MaxEnt deep IRL or the mse ablation) on
    the cell's train/val windows, then forecast the cell's test windows: per-window
    errors, losses and metadata. No checkpoint (see rule model_kept)."""
    input:
        draw=CELL.draw_npz(),
    output:
        **MODEL_OUTPUTS,
    params:
        # Only this variant's resolved flat settings, so adding or editing another
        # ablation entry leaves this job's results valid.
        settings=lambda w: STUDY.settings[w.variant],
    log:
        MODEL_RUN.log("model"),
    benchmark:
        MODEL_RUN.benchmark("model")
    threads: 1
    resources:
        mem_mb=4000,
        runtime=120,
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/model.py"


# The runs config keep_models names also keep their state dict (model.pt); the
# wildcard constraints select exactly those (medirl.study.KeepModels is a product
# of lists), and the ruleorder gives them this rule rather than rule model.
if STUDY.kept_runs():

    use rule model as model_kept with:
        output:
            **MODEL_OUTPUTS,
            model=f"{MODEL_RUN.train_dir()}/model.pt",
        wildcard_constraints:
            **kept_constraints(),

    ruleorder: model_kept > model
