"""Each window's conditions and the errors per condition (medirl.conditions), against hand-computed values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from factories import make_windows, random_walkers, walker
from medirl.conditions import DENSITY_RADIUS, condition_table, window_conditions
from medirl.data.windows import SplitData, file_identity
from medirl.layout import Cell, RunKey
from medirl.metrics import per_window_errors
from medirl.report.render import _conditions


def test_density_speed_and_speed_change_by_hand():
    steady = walker(speed=1.0)                                  # 0.4 m per step throughout
    stopping = walker(speed=1.5, accel=-0.2)                    # loses 0.2 m/s per step
    near = walker(speed=1.0, start=(0.0, DENSITY_RADIUS - 0.1))  # beside the steady walker at every frame
    far = walker(speed=1.0, start=(0.0, DENSITY_RADIUS + 0.1))
    w = make_windows([steady, stopping], neighbours=[[near, far], []])
    c = window_conditions(w)
    assert c["density"].tolist() == [1, 0]
    # Observed speed: the last observed step (samples 6 -> 7). The stopping walker's speed after
    # step k is max(1.5 - 0.2 k, 0): 0.3 m/s after step 6; its late future steps (16..19) stand still.
    assert c["speed"].tolist() == pytest.approx([1.0, 0.3])
    assert c["speed_change"].tolist() == pytest.approx([0.0, -0.3])


def test_condition_table_bins_each_method_on_the_same_windows_and_pools_the_splits():
    conditions = pd.DataFrame({"dataset": ["d"] * 4, "split": ["a", "a", "b", "b"], "window_id": ["w0", "w1", "w2", "w3"],
                               "density": [0, 4, 4, 7], "speed": [0.2, 1.2, 1.2, 1.6],
                               "speed_change": [-0.5, 0.0, 0.0, 0.3]})
    per_window = pd.DataFrame([{"dataset": "d", "split": s, "method": m, "seed": seed, "window_id": w,
                                "ade": ade + (0.1 if m == "cv" else 0.0) + 0.01 * seed, "fde": 2 * ade}
                               for m in ("cv", "extended") for seed in (0, 1)
                               for s, w, ade in (("a", "w0", 1.0), ("a", "w1", 2.0), ("b", "w2", 3.0), ("b", "w3", 4.0))])
    table = condition_table(per_window, conditions)
    row = lambda split, method, factor, b: table[(table.split == split) & (table.method == method)  # noqa: E731
                                                & (table.factor == factor) & (table.bin == b)].iloc[0]
    # density 3-5 pools w1 (split a) and w2 (split b): mean ADE over both seeds.
    pooled = row("all", "extended", "density", "3–5")
    assert pooled.n_windows == 2 and pooled.ade == pytest.approx(np.mean([2.0, 2.01, 3.0, 3.01]))
    assert row("all", "cv", "density", "3–5").ade == pytest.approx(pooled.ade + 0.1)
    assert row("a", "extended", "speed_change", "decelerating").n_windows == 1
    assert row("b", "extended", "speed", "≥ 1.5").ade == pytest.approx(4.005)
    assert set(table[table.factor == "density"].bin) == {"0", "3–5", "6+"}  # no window with 1-2 neighbours


def test_a_validation_round_s_conditions_are_those_of_the_windows_it_scores(tmp_path):
    """A subset scored on validation windows is binned by its validation windows' conditions,
    not by the test windows its draw also holds."""
    cell = Cell("eth_ucy", "eth_loso", "parts_val", 0)
    data = SplitData(train=random_walkers(4, seed=1), val=random_walkers(6, seed=2), test=random_walkers(5, seed=3))
    draw = tmp_path / "seed0.npz"
    data.save(draw, identity=file_identity(cell))
    errors = tmp_path / RunKey("eth_ucy", "eth_loso", "parts_val", "cv", 0).eval_csv()
    errors.parent.mkdir(parents=True)
    per_window_errors(data.val.fut[:, :, :2], data.val.fut, window_id=data.val.window_id).to_csv(errors, index=False)
    table = _conditions([errors], {cell: draw}, "parts_val", "val")
    speed = table[table.factor == "speed"].set_index("bin")["n_windows"]
    expected = pd.cut(window_conditions(data.val)["speed"], [0, 0.5, 1.0, 1.5, np.inf], right=False,
                      labels=["< 0.5", "0.5–1.0", "1.0–1.5", "≥ 1.5"]).value_counts()
    assert speed.sum() == 6 and all(speed[b] == expected[b] for b in speed.index)
