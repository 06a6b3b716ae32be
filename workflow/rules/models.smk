"""MEDIRL models: one job per (dataset, split, subset, variant) trains and scores every seed of its subset."""


rule model:
    """Train the reward network of one variant (MaxEnt deep IRL or the mse ablation) on
    each seed's train/val windows of the cell, then forecast that cell's test windows:
    per-window errors, losses and the run record per run (medirl.train.save_run), and
    the state dict of the runs config keep_models names (and of every run whose network another
    entry forecasts with: an entry that changes only forecast settings trains nothing; or may take
    its deterministic forecast from: deterministic_from, medirl.choice). The seeds run one after the other in one
    process (medirl.study.ModelJob), so the start-up is paid once per job; the two
    output folders hold exactly the runs' files (medirl.study.RunKey paths)."""
    input:
        draws=lambda w: [run.cell().draw_npz() for run in STUDY.job_runs(ModelJob(**w))],
        # An entry that changes only forecast settings forecasts with the networks its parent's job
        # trained and kept (medirl.study.Study.trained_by): that job's train folder.
        trained=lambda w: [job.train_dir() for job in [STUDY.trained_by(ModelJob(**w))] if job is not None],
        # An entry with deterministic_from reads the networks those entries' jobs trained and kept in the cell
        # (medirl.choice): their train folders.
        chosen_from=lambda w: [job.train_dir() for job in STUDY.deterministic_sources(ModelJob(**w))],
    output:
        errors=directory(MODEL_JOB.eval_dir()),
        runs=directory(MODEL_JOB.train_dir()),
    params:
        # Only this variant's resolved flat settings, so adding or editing another
        # ablation entry leaves this job's results valid.
        settings=lambda w: STUDY.settings[w.variant],
        seeds=lambda w: list(STUDY.seeds_of(w.subset)),
        keep=lambda w: STUDY.kept_seeds(ModelJob(**w)),
        trained_by=lambda w: getattr(STUDY.trained_by(ModelJob(**w)), "variant", ""),
    log:
        MODEL_JOB.log("model"),
    benchmark:
        MODEL_JOB.benchmark("model")
    threads: 1
    # The costliest jobs first, and the jobs they read before them (the benchmark's univ forecasts would
    # otherwise end the study alone).
    priority: lambda w: STUDY.job_priority(ModelJob(**w))
    resources:
        # The memory estimate of medirl.footprint is checked against this at startup.
        mem_mb=MODEL_JOB_MEM_MB,
        runtime=lambda w: 120 * len(STUDY.seeds_of(w.subset)),
    conda:
        "../../envs/medirl.yaml"
    script:
        "../scripts/model.py"
