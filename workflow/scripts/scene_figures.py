"""Job script of rule scene_figures: a kept model's forecasts over the scene, and one window's reward.

Loads the checkpoint (``medirl.train.load_checkpoint``, ``weights_only=True``), the
cell's windows it was scored on and the dataset's scene maps and reference frames,
then draws with ``medirl.report.scene_figures.draw_scene_figures``.

Debug outside Snakemake: ``.venv/bin/python workflow/scripts/scene_figures.py``.
"""

from _helpers import job_logging, mock_snakemake
from medirl.data.windows import SplitData, file_identity
from medirl.report.config import ReportConfig
from medirl.report.published import label
from medirl.report.scene_figures import draw_scene_figures, load_reference_frames
from medirl.runtime import RuntimeConfig
from medirl.scene import load_scene_maps
from medirl.study import RunKey, Study
from medirl.train import load_checkpoint

if "snakemake" not in globals():
    snakemake = mock_snakemake("scene_figures")

with job_logging(snakemake):
    run = RunKey(**snakemake.params.run)
    cfg = ReportConfig.from_dict(snakemake.params.report, where="report")
    device = RuntimeConfig.from_dict({"device": snakemake.config["device"]}, where="config").setup(
        threads=snakemake.threads, seed=run.seed
    )
    dataset = Study.dataset_config(snakemake.config, run.dataset)
    scene_maps = load_scene_maps(dataset, snakemake.params.data_dir)
    frames = load_reference_frames(dataset, snakemake.params.data_dir, scene_maps)
    model = load_checkpoint(run.model_pt(), run.model_json(), device)
    rows = draw_scene_figures(
        model, SplitData.load(snakemake.input.draw, identity=file_identity(run.cell())), scene_maps, frames, seed=run.seed, device=device,
        n_windows=cfg.scene_figure_windows, dpi=cfg.dpi, title=f"{label(run.method)}, {run.path()}",
        out={"scene_forecasts": snakemake.output.forecasts, "scene_reward": snakemake.output.reward},
        baselines=Study.baseline_specs({"baselines": snakemake.params.baselines}),
    )
    print(f"{run.path()}: drew test windows {list(rows)}")
