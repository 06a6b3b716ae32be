"""Config-driven loader: synthetic datasets in other units/rates, validation errors, the Social-GAN cut rule."""

from __future__ import annotations

import hashlib
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from medirl.data import DatasetConfig, DataValidationError, load_split
from medirl.data.cutting import cut_windows
from medirl.data.loaders import load_tracks
from medirl.data.splits import cache_key

QUIET = {"log": lambda m: None}


def dataset(tmp: Path, files: dict[str, str], fmt: dict, splits=None, **extra) -> DatasetConfig:
    """Write ``files`` under ``tmp/synth`` and describe them as a config entry (with real checksums)."""
    root = tmp / "synth"
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    entry = {
        "root": "synth",
        "files": [{"path": n, "url": f"https://example.invalid/{n}",
                   "sha256": hashlib.sha256((root / n).read_bytes()).hexdigest()} for n in files],
        "scenes": sorted({n.split(".")[0] for n in files}),
        "parts": {"all": "{scene}.csv"},
        "format": fmt,
        "splits": splits or {"s": {"kind": "random", "seed": 1, "test_fraction": 0.34, "val_fraction": 0.5}},
        **extra,
    }
    return DatasetConfig.from_dict(entry, "datasets.synth")


def walkers_csv(dt: float, duration: float, unit_scale: float, header="t,pid,X,Y", n_peds=3,
                fn=lambda p, t: (1.0 + 0.3 * p + 1.1 * t, 2.0 - p + 0.2 * t * t)) -> str:
    """CSV of ``n_peds`` walkers sampled every ``dt`` s; positions ``fn`` in metres written / ``unit_scale``."""
    lines = [header]
    for k in range(int(round(duration / dt)) + 1):
        t = k * dt
        for p in range(n_peds):
            x, y = fn(p, t)
            lines.append(f"{t:.4f},{p},{x / unit_scale:.6f},{y / unit_scale:.6f}")
    return "\n".join(lines) + "\n"


CSV_FMT = {"columns": {"time": "t", "id": "pid", "x": "X", "y": "Y"}, "target_dt": 0.4}


def test_millimetres_at_10_hz_resampled_to_0_4_s(tmp_path):
    cfg = dataset(tmp_path, {"a.csv": walkers_csv(0.1, 10.0, 0.001)}, {**CSV_FMT, "unit": "mm", "native_dt": 0.1})
    tracks = load_tracks(tmp_path / "synth" / "a.csv", "a", cfg.format, cfg.neighbours, **QUIET)
    assert tracks.dt == 0.4 and tracks.step.max() == 25  # 0..10 s on the 0.4 s grid
    w, _ = cut_windows(tracks, "sliding", **QUIET)
    assert len(w) == 3 * (26 - 20 + 1)  # 3 walkers x 7 start frames
    i = int(np.flatnonzero(w.window_id == "a:0.8:1")[0])
    t = 0.8 + 0.4 * np.arange(20)
    want = np.stack([1.0 + 0.3 + 1.1 * t, 2.0 - 1 + 0.2 * t * t], -1)
    np.testing.assert_allclose(np.concatenate([w.obs[i], w.fut[i]]), want, atol=1e-6)
    # the two other walkers are the neighbours, at the same 8 times
    np.testing.assert_allclose(w.neighbours[i, 0], np.stack([1.0 + 1.1 * t[:8], 2.0 + 0.2 * t[:8] ** 2], -1),
                               atol=1e-6)


def test_off_grid_rate_is_linearly_interpolated(tmp_path):
    """4 Hz samples (0.25 s) of straight walkers in cm: interpolation onto 0.4 s is exact for lines."""
    line = lambda p, t: (0.5 * p + 1.3 * t, -0.7 * t)  # noqa: E731
    cfg = dataset(tmp_path, {"b.csv": walkers_csv(0.25, 12.0, 0.01, fn=line)},
                  {**CSV_FMT, "unit": "cm", "native_dt": 0.25})
    split = load_split(cfg, "s", tmp_path, **QUIET)
    w = split.test
    first = np.array([float(x.split(":")[1]) for x in w.window_id])
    pid = np.array([int(x.split(":")[2]) for x in w.window_id])
    t = first[:, None] + 0.4 * np.arange(8)
    np.testing.assert_allclose(w.obs[..., 0], 0.5 * pid[:, None] + 1.3 * t, atol=1e-6)
    np.testing.assert_allclose(w.obs[..., 1], -0.7 * t, atol=1e-6)


def test_pixels_frames_whitespace_no_header(tmp_path):
    """ETH-like layout in pixels: ``frame id x y`` with blanks, 25 fps frames every 10 frames."""
    rows = [f"{10 * k}  {p}   {100 * p + 5 * k} {50 + 2 * k}" for k in range(25) for p in (7, 8)]
    fmt = {"columns": {"frame": 0, "id": 1, "x": 2, "y": 3}, "header": False, "delimiter": "whitespace",
           "unit": "px", "pixel_scale": 0.02, "frame_dt": 0.04, "native_dt": 0.4}
    cfg = dataset(tmp_path, {"c.csv": "\n".join(rows) + "\n"}, fmt)
    tracks = load_tracks(tmp_path / "synth" / "c.csv", "c", cfg.format, cfg.neighbours, **QUIET)
    w, _ = cut_windows(tracks, "sliding", **QUIET)
    assert len(w) == 2 * 6 and w.window_id[0] == "c:0:7"
    np.testing.assert_allclose(w.obs[0, :, 0], 0.02 * (700 + 5 * np.arange(8)))
    np.testing.assert_allclose(w.obs[0, :, 1], 0.02 * (50 + 2 * np.arange(8)))


def test_speed_glitch_dropped_and_logged(tmp_path):
    text = walkers_csv(0.4, 10.0, 1.0, n_peds=2).splitlines()
    glitch = 1 + 2 * 10  # walker 0 at t = 4.0 s jumps 400 m away for one sample
    t, p, x, y = text[glitch].split(",")
    text[glitch] = f"{t},{p},{float(x) + 400},{y}"
    cfg = dataset(tmp_path, {"d.csv": "\n".join(text) + "\n"}, {**CSV_FMT, "native_dt": 0.4})
    logs = []
    tracks = load_tracks(tmp_path / "synth" / "d.csv", "d", cfg.format, cfg.neighbours, log=logs.append)
    assert any("dropped 1 sample" in m for m in logs)
    assert len(tracks.step) == 2 * 26 - 1 and np.abs(tracks.pos[:, 0]).max() < 100


@pytest.mark.parametrize("fmt, unit_scale, error", [
    # x read from the id column: constant within each track.
    ({**CSV_FMT, "columns": {"time": "t", "id": "pid", "x": "pid", "y": "Y"}}, 1.0,
     "x (format.columns.x = 'pid') is constant within every track and differs between tracks: it is an id column"),
    # metres read as centimetres, centimetres read as metres: 1/100 and 100x the walking speed.
    ({**CSV_FMT, "unit": "cm"}, 1.0, "median speed 0.0228 m/s (format.unit 'cm') is outside [0.05, 20.0] m/s"),
    (CSV_FMT, 0.01, "median speed 228 m/s (format.unit 'm') is outside [0.05, 20.0] m/s"),
])
def test_an_id_column_or_a_wrong_unit_is_an_error_naming_the_file_and_key(tmp_path, fmt, unit_scale, error):
    cfg = dataset(tmp_path, {"w.csv": walkers_csv(0.4, 10.0, unit_scale)}, {**fmt, "native_dt": 0.4})
    with pytest.raises(DataValidationError, match=re.escape(f"{tmp_path / 'synth' / 'w.csv'}: {error}")):
        load_tracks(tmp_path / "synth" / "w.csv", "w", cfg.format, cfg.neighbours, log=lambda m: None)


def test_whole_number_coordinates_are_logged_as_a_warning_not_an_error(tmp_path):
    fn, warning = lambda p, t: (float(p + round(t / 0.4)), float(2 * p + round(t / 2))), "every x and y is a whole number of m"
    cfg = dataset(tmp_path, {"w.csv": walkers_csv(0.4, 10.0, 1.0, fn=fn)}, {**CSV_FMT, "native_dt": 0.4})
    logs = []
    tracks = load_tracks(tmp_path / "synth" / "w.csv", "w", cfg.format, cfg.neighbours, log=logs.append)
    assert len(tracks.step) > 0  # not fatal
    warned = [m for m in logs if m.startswith("warning: ")]
    assert len(warned) == 1 and warning in warned[0] and str(tmp_path / "synth" / "w.csv") in warned[0], logs


def test_plausible_walkers_give_no_warning(tmp_path):
    cfg = dataset(tmp_path, {"w.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4})
    logs = []
    load_tracks(tmp_path / "synth" / "w.csv", "w", cfg.format, cfg.neighbours, log=logs.append)
    assert not [m for m in logs if "warning" in m], logs


def test_tracklet_windows_and_empty_split_error(tmp_path):
    # 4 tracklets of 20 samples and one of 19 (skipped, logged)
    rows = ["time,tid,x,y"] + [f"{0.4 * k:.2f},{tid},{tid + 0.5 * k},{k}" for tid in range(5)
                               for k in range(19 if tid == 4 else 20)]
    cfg = dataset(tmp_path, {"e.csv": "\n".join(rows) + "\n"}, {**CSV_FMT, "columns": {
        "time": "time", "id": "tid", "x": "x", "y": "y"}, "native_dt": 0.4}, windowing="tracklet",
        splits={"s": {"kind": "random", "seed": 3, "test_fraction": 0.25, "val_fraction": 0.0}})
    logs = []
    tracks = load_tracks(tmp_path / "synth" / "e.csv", "e", cfg.format, cfg.neighbours, **QUIET)
    w, track = cut_windows(tracks, "tracklet", log=logs.append)
    assert len(w) == 4 and list(track) == ["0", "1", "2", "3"] and "skipped 1 track" in logs[0]
    np.testing.assert_allclose(w.fut[2, :, 0], 2 + 0.5 * np.arange(8, 20))
    assert w.neighbours.shape[1] == 4  # the other three tracklets, and the short one, overlap in time
    with pytest.raises(ValueError, match=r"datasets\.synth\.splits\.s: the val set has no windows"):
        load_split(cfg, "s", tmp_path, **QUIET)


def test_cache_key_depends_on_config_and_checksums(tmp_path):
    cfg = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4})
    other = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4, "max_speed": 5})
    changed = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.4, 1.0)}, {**CSV_FMT, "native_dt": 0.4})
    keys = {cache_key(c, "s") for c in (cfg, other, changed)}
    assert len(keys) == 3 and cache_key(cfg, "s") == cache_key(cfg, "s")
    # Another split added leaves the key alone; this split's own spec changed does not.
    s = {"kind": "random", "seed": 1, "test_fraction": 0.34, "val_fraction": 0.5}
    more = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4},
                   splits={"s": s, "t": {**s, "seed": 2}})
    assert cache_key(more, "s") == cache_key(cfg, "s") != cache_key(more, "t")
    reseeded = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4},
                       splits={"s": {**s, "seed": 2}})
    assert cache_key(reseeded, "s") != cache_key(cfg, "s")


def test_a_truncated_window_cache_is_rebuilt_and_logged(tmp_path):
    cfg = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 20.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4})
    first = load_split(cfg, "s", tmp_path, cache_dir=tmp_path / "cache", **QUIET)
    cache = tmp_path / "cache" / "synth" / "s.npz"
    data = cache.read_bytes()
    cache.write_bytes(data[: len(data) // 2])
    logs = []
    again = load_split(cfg, "s", tmp_path, cache_dir=tmp_path / "cache", log=logs.append)
    assert any(f"{cache}: cannot read the windows" in m and "rebuilding it" in m for m in logs), logs
    np.testing.assert_array_equal(again.test.obs, first.test.obs)
    assert cache.read_bytes() != data[: len(data) // 2]  # written again, whole
    assert load_split(cfg, "s", tmp_path, cache_dir=tmp_path / "cache", log=logs.append).test.window_id.tolist() == \
        first.test.window_id.tolist()


def test_modified_file_is_refused(tmp_path):
    cfg = dataset(tmp_path, {"a.csv": walkers_csv(0.4, 10.0, 1.0)}, {**CSV_FMT, "native_dt": 0.4})
    (tmp_path / "synth" / "a.csv").write_text(walkers_csv(0.4, 10.0, 1.0).replace("1.1", "1.2", 1) + "\n")
    with pytest.raises(Exception, match="does not match the dataset config"):
        load_split(cfg, "s", tmp_path, **QUIET)


# --------------------------------------------------------------------------- validation errors

ETH_FMT = {"columns": {"frame": 0, "id": 1, "x": 2, "y": 3}, "header": False, "delimiter": "\t",
           "frame_dt": 0.04, "native_dt": 0.4}


def eth_lines(n_frames=6, peds=(1, 2)) -> list[str]:
    return [f"{10 * k}\t{p}.0\t{1.0 + k * 0.4:.2f}\t{p + 0.1 * k:.2f}" for k in range(n_frames) for p in peds]


def read_error(tmp: Path, lines: list[str]) -> str:
    path = tmp / "bad.txt"
    path.write_text("\n".join(lines) + "\n")
    cfg = DatasetConfig.from_dict({
        "root": ".", "files": [{"path": "bad.txt", "url": "u", "sha256": "0" * 64}], "scenes": ["bad"],
        "parts": {"all": "{scene}.txt"}, "format": ETH_FMT, "splits": {"s": {"kind": "random", "seed": 0}}},
        "datasets.x")
    with pytest.raises(DataValidationError) as info:
        load_tracks(path, "bad", cfg.format, cfg.neighbours, **QUIET)
    return str(info.value)


@pytest.mark.parametrize("corrupt, message", [
    (lambda f: f[:2] + ["abc", f[3]], "malformed (not a number) 'abc'"),
    (lambda f: f[:3] + ["nan"], "non-finite value 'nan'"),
    (lambda f: f[:2] + ["inf", f[3]], "non-finite value 'inf'"),
    (lambda f: f + ["9"], "expected 4 fields, found 5"),
    (lambda f: f[:3], "expected 4 fields, found 3"),
    (lambda f: f[:2] + ["", f[3]], "missing field"),
])
def test_malformed_line_names_file_and_line(tmp_path, corrupt, message):
    lines = eth_lines()
    lines[6] = "\t".join(corrupt(lines[6].split("\t")))
    err = read_error(tmp_path, lines)
    assert "bad.txt:7:" in err and message in err


def test_duplicate_and_backwards_time(tmp_path):
    lines = eth_lines()
    err = read_error(tmp_path, lines[:5] + [lines[2]] + lines[5:])
    assert "bad.txt:6: duplicate row for track '1.0' at time 10 (first seen on line 3)" in err
    lines = eth_lines()
    lines[2], lines[6] = lines[6], lines[2]  # ped 1: frame 0 (line 1), 30 (line 3), then 20 (line 5)
    err = read_error(tmp_path, lines)
    assert "bad.txt:5: time goes backwards within track '1.0' (after line 3)" in err


def test_blank_lines_are_skipped_keeping_line_numbers(tmp_path):
    lines = eth_lines()
    lines.insert(3, "")
    lines[7] = lines[7].replace("\t1.0\t", "\t\t")  # file line 8 (after the blank line 4)
    assert "bad.txt:8: empty id field" in read_error(tmp_path, lines)


def test_header_column_missing(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("t,b,c\n1,2,3\n")
    cfg = DatasetConfig.from_dict({
        "root": ".", "files": [{"path": "h.csv", "url": "u", "sha256": "0" * 64}], "scenes": ["h"],
        "parts": {"all": "{scene}.csv"}, "format": {**CSV_FMT, "native_dt": 0.4},
        "splits": {"s": {"kind": "random", "seed": 0}}}, "datasets.x")
    with pytest.raises(DataValidationError, match=r"h.csv: column 'pid' \(format.columns.id\) not found in header"):
        load_tracks(path, "h", cfg.format, cfg.neighbours, **QUIET)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n_frames=st.integers(2, 8), line_no=st.integers(0, 100),
       bad=st.sampled_from(["x", "1..2", "nan", "-inf", "", "1,5", "--1"]), column=st.sampled_from([0, 2, 3]))
def test_property_any_corrupted_field_is_reported_at_its_line(tmp_path, n_frames, line_no, bad, column):
    lines = eth_lines(n_frames)
    line_no %= len(lines)
    fields = lines[line_no].split("\t")
    fields[column] = bad
    lines[line_no] = "\t".join(fields)
    with tempfile.TemporaryDirectory(dir=tmp_path) as d:
        err = read_error(Path(d), lines)
    assert f"bad.txt:{line_no + 1}:" in err


# --------------------------------------------------------------------------- Social-GAN rule vs brute force

def reference_windows(rows: np.ndarray):
    """Literal Social-GAN loop: frame list, 20 consecutive entries, peds present in all, count > 1."""
    frames = np.unique(rows[:, 0])
    out = {}
    for idx in range(len(frames) - 19):
        seq = frames[idx:idx + 20]
        in_seq = rows[np.isin(rows[:, 0], seq)]
        full = [p for p in np.unique(in_seq[:, 1]) if (in_seq[:, 1] == p).sum() == 20]
        if len(full) <= 1:
            continue
        obs_frames = seq[:8]
        for p in full:
            others = sorted({q for q in in_seq[np.isin(in_seq[:, 0], obs_frames), 1] if q != p},
                            key=lambda q: str(int(q)))
            nb = np.full((len(others), 8, 2), np.nan)
            for j, q in enumerate(others):
                for k, f in enumerate(obs_frames):
                    r = rows[(rows[:, 0] == f) & (rows[:, 1] == q)]
                    if len(r):
                        nb[j, k] = r[0, 2:]
            traj = np.stack([rows[(rows[:, 0] == f) & (rows[:, 1] == p)][0, 2:] for f in seq])
            out[f"r:{int(seq[0])}:{int(p)}"] = (traj, nb)
    return out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_property_sliding_windows_match_social_gan_loop(tmp_path, data):
    n_frames = data.draw(st.integers(20, 28))
    n_peds = data.draw(st.integers(2, 5))
    gaps = data.draw(st.lists(st.sampled_from([1, 1, 1, 2, 5]), min_size=n_frames, max_size=n_frames))
    frame_numbers = 10 * np.cumsum(gaps)
    # each ped: one presence interval, sometimes with a hole (so some peds miss the 20-frame rule)
    presence = np.zeros((n_frames, n_peds), dtype=bool)
    for p in range(n_peds):
        kind = data.draw(st.sampled_from(["whole", "whole", "whole", "interval", "holed"]))
        a = 0 if kind == "whole" else data.draw(st.integers(0, n_frames - 1))
        b = n_frames if kind == "whole" else data.draw(st.integers(a + 1, n_frames))
        presence[a:b, p] = True
        if kind == "holed":
            presence[data.draw(st.integers(0, n_frames - 1)), p] = False
    rng = np.random.default_rng(data.draw(st.integers(0, 2 ** 16)))
    # smooth random walks (steps of ~0.3 m per frame) so no sample trips the 10 m/s glitch filter
    walk = np.round(np.cumsum(0.3 * rng.normal(size=(n_frames, n_peds, 2)), axis=0), 2)
    rows = np.array([[f, p, *walk[k, p]] for k, f in enumerate(frame_numbers)
                     for p in range(n_peds) if presence[k, p]])
    if len(rows) == 0:
        return
    with tempfile.TemporaryDirectory(dir=tmp_path) as d:
        path = Path(d) / "r.txt"
        path.write_text("\n".join(f"{int(f)}\t{int(p)}\t{x}\t{y}" for f, p, x, y in rows) + "\n")
        cfg = DatasetConfig.from_dict({
            "root": ".", "files": [{"path": "r.txt", "url": "u", "sha256": "0" * 64}], "scenes": ["r"],
            "parts": {"all": "{scene}.txt"}, "format": ETH_FMT, "splits": {"s": {"kind": "random", "seed": 0}}},
            "datasets.x")
        w, _ = cut_windows(load_tracks(path, "r", cfg.format, cfg.neighbours, **QUIET), "sliding", **QUIET)
    want = reference_windows(rows)
    assert sorted(w.window_id) == sorted(want)
    event(f"windows: {min(len(want), 5)}+" if len(want) >= 5 else f"windows: {len(want)}")
    for i, wid in enumerate(w.window_id):
        traj, nb = want[wid]
        np.testing.assert_array_equal(np.concatenate([w.obs[i], w.fut[i]]), traj)
        got = w.neighbours[i][~np.isnan(w.neighbours[i, :, :, 0]).all(axis=1)]
        np.testing.assert_array_equal(got, nb)
