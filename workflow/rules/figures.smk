"""The report's scene figures: a kept model's forecasts over the scene's reference frame
and one window's learned reward over the lattice (medirl.report.scene_figures).

They train nothing: they draw the checkpoint a model job kept (config keep_models) of
config report.scene_figure_variant (default: the reference variant) on split
report.scene_figure_split. Without such a kept run there is no job, and the report
says why. The run (SCENE_RUN) and the list of PNGs (scene_figures) are in common.smk.
"""


if SCENE_RUN is not None:

    rule scene_figures:
        """Draw a few test windows of the kept run over the scene (observed, truth,
        deterministic forecast, the K samples) and one window's reward map."""
        input:
            # The model job's folder (rule model); the run's files are inside it
            # (the script finds them with the run's RunKey).
            runs=SCENE_RUN.job().train_dir(),
            draw=SCENE_RUN.cell().draw_npz(),
            # The scene maps and reference frames are fetched and verified with the dataset.
            checksums=expand(rules.fetch_data.output.checksums, dataset=SCENE_RUN.dataset),
        output:
            forecasts=report(
                f"{REPORT_ASSETS}/scene_forecasts.png",
                category="Forecasts over the scene",
                labels={"figure": "forecasts", "run": SCENE_RUN.path()},
                caption=f"{CAPTIONS}/scene_forecasts.rst",
            ),
            reward=report(
                f"{REPORT_ASSETS}/scene_reward.png",
                category="Forecasts over the scene",
                labels={"figure": "reward", "run": SCENE_RUN.path()},
                caption=f"{CAPTIONS}/scene_reward.rst",
            ),
        params:
            run=SCENE_RUN.as_dict(),
            report=config["report"],
            baselines=config["baselines"],
            data_dir=config["data_dir"],
        log:
            "logs/scene_figures.log",
        benchmark:
            "benchmarks/scene_figures.tsv"
        threads: 1
        resources:
            mem_mb=4000,
            runtime=15,
        conda:
            "../../envs/medirl.yaml"
        script:
            "../scripts/scene_figures.py"
