"""Config-driven reading of delimited trajectory files into tracks on a time grid.

One code path serves ETH/UCY (tab-separated ``frame ped_id x y``, no header),
THÖR-MAGNI (CSV with header, ``tracklet_id`` as unit, z = helmet height) and any
new dataset described by a ``FormatConfig``:

1. parse the selected columns as text and convert them, so a malformed line is
   reported as ``file:line`` (validation rules: no NaN/inf, no duplicate
   (time, id) rows, no time going backwards within a track);
2. scale lengths to metres and times to seconds;
3. drop physically impossible samples (faster than ``max_speed`` from the
   previous kept sample of the same track) and log how many;
4. assign recording groups (whose members may be neighbours of each other);
5. put every sample on the ``target_dt`` grid of its group: integer step
   ``round((t - t0_group) / target_dt)`` when the native step equals the target,
   otherwise linear interpolation of each track onto the grid (never across a gap
   longer than ``max_gap``).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from .config import FormatConfig

_NON_FINITE_WORDS = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}
#: Largest allowed distance of a time stamp from the grid, in steps, without resampling.
GRID_TOLERANCE = 0.1


class DataValidationError(ValueError):
    """Bad input data; the message names the file (and line) and what to fix."""


@dataclass(frozen=True)
class Tracks:
    """All samples of one file on the target time grid, sorted by (group, step, track)."""

    path: str
    """File the samples came from (for messages)."""
    scene: str
    """Scene name (used in window ids)."""
    group: np.ndarray
    """int64 (R,) recording group; only tracks of the same group are neighbours."""
    step: np.ndarray
    """int64 (R,) grid step index within the group (time = t0_group + step × dt)."""
    track: np.ndarray
    """int64 (R,) index into ``track_names``."""
    agent: np.ndarray
    """int64 (R,) physical agent (the ``agent`` column; = ``track`` without one); neighbours are agents."""
    pos: np.ndarray
    """float64 (R, D) positions in metres."""
    stamp: np.ndarray
    """str (R,) time label of the sample (the file's own text when not resampled)."""
    track_names: np.ndarray
    """str (T,) the file's track ids."""
    dt: float
    """Seconds per grid step."""


def _column_arg(col: str | int, header: list[str] | None, path: Path, key: str) -> int:
    """0-based column index for a configured column (name or index)."""
    if isinstance(col, int):
        if header is not None and col >= len(header):
            raise DataValidationError(f"{path}: column index {col} (format.columns.{key}) is out of range")
        return col
    if header is None or col not in header:
        raise DataValidationError(
            f"{path}: column {col!r} (format.columns.{key}) not found in header {header}")
    return header.index(col)


def read_table(path: str | Path, fmt: FormatConfig) -> tuple[pd.DataFrame, np.ndarray]:
    """Parse the configured columns of ``path``.

    Returns a frame with columns ``time`` (seconds), ``id`` (text), ``x``, ``y``
    [, ``z``] (metres) [, ``agent``] and ``time_text``, plus the 1-based file line of
    every row. Raises ``DataValidationError`` naming file and line for malformed or
    non-finite fields.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise DataValidationError(f"{path}: not UTF-8 text ({exc})") from exc
    return parse_table(text, path, fmt)


def check_first_lines(path: str | Path, fmt: FormatConfig, n_lines: int = 20) -> None:
    """Parse the first ``n_lines`` lines of ``path`` as :func:`read_table` parses the file: a column
    index or name the lines do not have, or a field that is not a number, is the same
    ``DataValidationError`` (naming the file, line and ``format`` key) in milliseconds."""
    path = Path(path)
    with open(path, "rb") as fh:
        head = b"".join(line for _, line in zip(range(n_lines), fh))
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataValidationError(f"{path}: not UTF-8 text ({exc})") from exc
    parse_table(text, path, fmt)


def parse_table(text: str, path: Path, fmt: FormatConfig) -> tuple[pd.DataFrame, np.ndarray]:
    """:func:`read_table` of the file ``path`` whose content is ``text``."""
    lines = text.splitlines()
    whitespace = fmt.delimiter == "whitespace"
    header = [h.strip() for h in _fields(lines[0], fmt)] if fmt.header and lines else None
    first_data = 1 if fmt.header else 0
    width = _field_count(lines, first_data, header, fmt, path)
    roles = fmt.columns.selected()
    usecols = {role: _column_arg(col, header, path, role) for role, col in roles.items()}
    try:
        raw = pd.read_csv(io.StringIO(text), sep=r"\s+" if whitespace else fmt.delimiter, header=None,
                          skiprows=first_data, dtype=str, keep_default_na=False, na_filter=False,
                          skip_blank_lines=False, names=range(width), engine="c")
    except pd.errors.ParserError as exc:
        raise DataValidationError(f"{path}: malformed input: {exc}") from exc
    line = np.arange(len(raw)) + first_data + 1
    blank = np.array([not ln.strip() for ln in lines[first_data:]], dtype=bool)
    if len(blank) != len(raw):
        raise DataValidationError(f"{path}: unusual line breaks (pandas read {len(raw)} rows, "
                                  f"{len(blank)} lines); use plain \\n or \\r\\n line ends")
    # Blank lines are ignored, keeping the file's line numbering for messages.
    raw, line = raw.loc[~blank], line[~blank]
    if len(raw) == 0:
        raise DataValidationError(f"{path}: file has no data rows")
    for role, idx in usecols.items():
        if idx >= width:
            raise DataValidationError(f"{path}: format.columns.{role} = {idx} but lines have {width} fields")
    df = pd.DataFrame(_convert_columns(raw, line, usecols, roles, fmt, path))
    time_role = "frame" if fmt.columns.frame is not None else "time"
    df["time"] = df.pop(time_role) * fmt.seconds_per_time_unit
    for axis in ("x", "y", "z"):
        if axis in df:
            df[axis] = df[axis] * fmt.metres_per_unit
    return df, line


def _fields(line: str, fmt: FormatConfig) -> list[str]:
    """The fields of one line (``format.delimiter``; ``whitespace``: any run of blanks)."""
    return line.split() if fmt.delimiter == "whitespace" else line.split(fmt.delimiter)


def _field_count(lines: list[str], first_data: int, header: list[str] | None, fmt: FormatConfig, path: Path) -> int:
    """Fields per line, the same on every non-blank data line (else an error naming the line).

    Counted here: pandas pads short lines silently and infers the width from the first
    line, so a wrong field count would otherwise go unnoticed. (Quoted fields containing
    the delimiter are therefore not supported.)
    """
    width = len(header) if header is not None else None
    for i in range(first_data, len(lines)):
        if not lines[i].strip():
            continue
        n = len(_fields(lines[i], fmt))
        if width is None:
            width = n
        elif n != width:
            raise DataValidationError(f"{path}:{i + 1}: malformed line: expected {width} fields, found {n}")
    if width is None:
        raise DataValidationError(f"{path}: file has no data rows")
    return width


def _convert_columns(raw: pd.DataFrame, line: np.ndarray, usecols: dict[str, int], roles: dict, fmt: FormatConfig,
                     path: Path) -> dict[str, np.ndarray]:
    """Role -> values of the selected text columns: ids stripped (none empty), numbers finite
    (else an error naming the line), and the time column's own text as ``time_text``."""
    time_role = "frame" if fmt.columns.frame is not None else "time"
    out = {}
    for role, idx in usecols.items():
        text = raw[idx]
        if role in ("id", "agent"):
            text = text.str.strip()
            empty = (text == "").to_numpy()
            if empty.any():
                raise DataValidationError(f"{path}:{line[np.argmax(empty)]}: empty {role} field "
                                          f"(column {roles[role]!r})")
            out[role] = text.to_numpy(dtype=str)
            continue
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64)  # tolerates blanks around numbers
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.argmax(bad))
            word = text.iloc[i].strip()
            what = ("missing field" if word == "" else "non-finite value" if word.lower() in _NON_FINITE_WORDS
                    else "malformed (not a number)")
            raise DataValidationError(
                f"{path}:{line[i]}: {what} {word!r} in column {roles[role]!r} ({role}); fix or remove the line")
        out[role] = values
        if role == time_role:
            out["time_text"] = text.str.strip().to_numpy(dtype=str)
    return out


#: Median speed (m/s) outside which a file's unit, time step or columns are wrong: pedestrians
#: walk at about 1.3 m/s (the shipped files' medians are 0.5 to 2.5 m/s), and a length unit off
#: by 100x (centimetres read as metres: 0.005 to 0.025 m/s, metres read as centimetres: 50 m/s and more)
#: falls outside; a crowd that mostly stands still would too.
PLAUSIBLE_MEDIAN_SPEED = (0.05, 20.0)


def implausible_data(df: pd.DataFrame, fmt: FormatConfig) -> str | None:
    """What shows that a file was read with the wrong columns or units, or None: a coordinate
    constant within every track and differing between tracks (the id column), or a median
    speed no crowd of pedestrians has (a wrong ``format.unit`` or ``format.native_dt``).
    Read that way, every table of the study would be wrong, so the loader refuses the file."""
    moving = df.groupby("id").filter(lambda tr: len(tr) > 1)
    for axis in ("x", "y"):
        if len(moving) and (moving.groupby("id")[axis].nunique() == 1).all() and df[axis].nunique() > 1:
            return (f"{axis} (format.columns.{axis} = {getattr(fmt.columns, axis)!r}) is constant within every "
                    f"track and differs between tracks: it is an id column, not a coordinate; fix format.columns.{axis}")
    ordered = df.sort_values(["id", "time"], kind="stable")
    same = ordered["id"].to_numpy()[1:] == ordered["id"].to_numpy()[:-1]
    steps = np.diff(ordered[["x", "y", "time"]].to_numpy(), axis=0)[same]
    speed = np.hypot(steps[:, 0], steps[:, 1]) / np.maximum(steps[:, 2], 1e-12)
    low, high = PLAUSIBLE_MEDIAN_SPEED
    if len(speed) and not low <= float(np.median(speed)) <= high:
        return (f"median speed {np.median(speed):.3g} m/s (format.unit {fmt.unit!r}) is outside [{low}, {high}] m/s, "
                "which no crowd of pedestrians has: fix format.unit, format.native_dt or the columns")
    return None


def plausibility_warnings(df: pd.DataFrame, fmt: FormatConfig) -> list[str]:
    """Signs that a file may have been read with the wrong columns or units (warnings, not errors:
    the data may be odd but right): integer coordinates in a metric unit (frame or pixel indices?)."""
    native = df[["x", "y"]].to_numpy() / fmt.metres_per_unit
    if fmt.unit != "px" and np.all(native == np.round(native)):
        return [f"every x and y is a whole number of {fmt.unit}: are these the right columns and unit?"]
    return []


def check_tracks(df: pd.DataFrame, line: np.ndarray, path: Path) -> None:
    """Duplicate (time, id) rows and time going backwards within a track are errors."""
    dup = df.duplicated(subset=["time", "id"], keep=False).to_numpy()
    if dup.any():
        rows = np.flatnonzero(dup)
        first = rows[0]
        twin = rows[1:][(df["id"].to_numpy()[rows[1:]] == df["id"].iat[first])
                        & (df["time"].to_numpy()[rows[1:]] == df["time"].iat[first])][0]
        raise DataValidationError(
            f"{path}:{line[twin]}: duplicate row for track {df['id'].iat[first]!r} at time "
            f"{df['time_text'].iat[first]} (first seen on line {line[first]})")
    order = np.argsort(df["id"].to_numpy(), kind="stable")  # file order within each track
    ids, t = df["id"].to_numpy()[order], df["time"].to_numpy()[order]
    back = (ids[1:] == ids[:-1]) & (t[1:] < t[:-1])
    if back.any():
        i = int(np.argmax(back))
        raise DataValidationError(
            f"{path}:{line[order[i + 1]]}: time goes backwards within track {ids[i + 1]!r} "
            f"(after line {line[order[i]]}); rows of a track must be in time order")


def drop_fast_samples(df: pd.DataFrame, max_speed: float) -> tuple[pd.DataFrame, int]:
    """Drop samples reached faster than ``max_speed`` (m/s, x-y plane) from the previous kept sample.

    A tracking glitch shows as one sample far off; dropping the sample whose
    incoming step is too fast and then measuring the next one from the last *kept*
    sample removes the spike without also removing the sample after it.
    """
    df = df.sort_values(["id", "time"], kind="stable")
    ids, t = df["id"].to_numpy(), df["time"].to_numpy()
    xy = df[["x", "y"]].to_numpy()
    same = ids[1:] == ids[:-1]
    speed = np.hypot(*(xy[1:] - xy[:-1]).T) / np.maximum(t[1:] - t[:-1], 1e-12)
    suspicious = np.unique(ids[1:][same & (speed > max_speed)])
    if len(suspicious) == 0:
        return df, 0
    keep = np.ones(len(df), dtype=bool)
    for tid in suspicious:  # only tracks with a jump take the sequential pass
        rows = np.flatnonzero(ids == tid)
        last = rows[0]
        for r in rows[1:]:
            v = math.hypot(*(xy[r] - xy[last])) / max(t[r] - t[last], 1e-12)
            if v > max_speed:
                keep[r] = False
            else:
                last = r
    return df.loc[keep], int((~keep).sum())


def thor_recording_groups(df_in_file_order: pd.DataFrame) -> np.ndarray:
    """Recording index of every row of a THÖR-MAGNI challenge file (rows in file order).

    Worked out from Scenario_5.csv: rows come in blocks, one helmet (``ag_id``) per
    block, and ``Time`` restarts at each block. Consecutive blocks with *different*
    helmets were recorded together (their durations agree: 229–233 s, 238–244 s,
    234–237 s, 332–333 s; a Visitors-Group-2 pair in the same recording walks at a
    median 0.83 m, other pairs never closer than 0.24 m), and a recording ends when
    a helmet repeats (one helmet cannot be in one recording twice). All rows share
    one ``map_name``, so it does not separate recordings here.
    """
    t = df_in_file_order["time"].to_numpy()
    agent = df_in_file_order["agent"].to_numpy()
    new_block = np.r_[True, t[1:] < t[:-1]]
    block = np.cumsum(new_block) - 1
    block_agent = agent[new_block]
    group_of_block = np.empty(len(block_agent), dtype=np.int64)
    group, seen = 0, set()
    for b, a in enumerate(block_agent):
        if a in seen:
            group, seen = group + 1, set()
        seen.add(a)
        group_of_block[b] = group
    return group_of_block[block]


def _to_grid(df: pd.DataFrame, fmt: FormatConfig,
             path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(group, step, track id, stamp, pos) per sample on the target grid; see the module docstring, step 5."""
    dt = fmt.target_dt
    t0 = df.groupby("group")["time"].transform("min").to_numpy()
    rel = (df["time"].to_numpy() - t0) / dt
    coords = ["x", "y", "z"] if "z" in df else ["x", "y"]
    if not fmt.resample:
        step = np.rint(rel)
        off = np.abs(rel - step)
        if off.max() > GRID_TOLERANCE:
            i = int(np.argmax(off))
            raise DataValidationError(
                f"{path}: time {df['time_text'].iat[i]} of track {df['id'].iat[i]!r} is {off[i]:.2f} steps off "
                f"the {dt} s grid; set format.native_dt to the real sample step so the tracks are resampled")
        return (df["group"].to_numpy(), step.astype(np.int64), df["id"].to_numpy(), df["time_text"].to_numpy(),
                df[coords].to_numpy())
    max_gap = fmt.max_gap if fmt.max_gap is not None else 1.5 * fmt.native_dt
    out = {k: [] for k in ("group", "step", "id", "stamp", "pos")}
    df = df.assign(rel=rel, t0=t0).sort_values(["group", "id", "time"], kind="stable")
    for (g, tid), tr in df.groupby(["group", "id"], sort=False):
        r, pos = tr["rel"].to_numpy(), tr[coords].to_numpy()
        # Split at gaps too long to interpolate, then sample each piece at the grid steps it covers.
        cuts = np.flatnonzero(np.diff(r) * dt > max_gap) + 1
        for piece in np.split(np.arange(len(r)), cuts):
            k = np.arange(math.ceil(r[piece[0]] - 1e-9), math.floor(r[piece[-1]] + 1e-9) + 1)
            if len(k) == 0:
                continue
            out["group"].append(np.full(len(k), g))
            out["step"].append(k)
            out["id"].append(np.full(len(k), tid, dtype=object))
            out["stamp"].append(np.array([f"{tr['t0'].iat[0] + kk * dt:.6g}" for kk in k]))
            out["pos"].append(np.stack([np.interp(k, r[piece], pos[piece, j]) for j in range(len(coords))], -1))
    if not out["step"]:
        raise DataValidationError(f"{path}: no track covers a whole {dt} s grid step after resampling")
    return (np.concatenate(out["group"]).astype(np.int64), np.concatenate(out["step"]).astype(np.int64),
            np.concatenate(out["id"]).astype(str), np.concatenate(out["stamp"]), np.concatenate(out["pos"]))


def load_tracks(path: str | Path, scene: str, fmt: FormatConfig, neighbours: str,
                log: Callable[[str], None] = print) -> Tracks:
    """Read, validate and grid one file (module docstring, steps 1–5)."""
    path = Path(path)
    df, line = read_table(path, fmt)
    check_tracks(df, line, path)
    problem = implausible_data(df, fmt)
    if problem:
        raise DataValidationError(f"{path}: {problem}")
    for warning in plausibility_warnings(df, fmt):
        log(f"warning: {path}: {warning}")
    if neighbours == "thor_recordings":
        df["group"] = thor_recording_groups(df)
    else:
        df["group"] = 0
    df, dropped = drop_fast_samples(df, fmt.max_speed)
    if dropped:
        log(f"{path.name}: dropped {dropped} sample(s) faster than {fmt.max_speed:g} m/s from the previous sample")
    group, step, ids, stamp, pos = _to_grid(df, fmt, path)
    codes, names = pd.factorize(ids, sort=True)
    if "agent" in df:
        per_track = df.groupby("id")["agent"].agg(["first", "nunique"])
        if (per_track["nunique"] > 1).any():
            tid = per_track.index[per_track["nunique"] > 1][0]
            raise DataValidationError(f"{path}: track {tid!r} has rows of more than one agent "
                                      f"(column {fmt.columns.agent!r})")
        agent = pd.factorize(per_track["first"].reindex(ids).to_numpy(), sort=True)[0]
        clash = pd.DataFrame({"g": group, "s": step, "a": agent}).duplicated().to_numpy()
        if clash.any():
            i = int(np.argmax(clash))
            raise DataValidationError(f"{path}: agent {per_track['first'].reindex(ids).iat[i]!r} is in two tracks "
                                      f"at once (track {ids[i]!r}, time {stamp[i]})")
    else:
        agent = codes
    order = np.lexsort((codes, step, group))
    return Tracks(path=str(path), scene=scene, group=group[order], step=step[order],
                  track=codes[order].astype(np.int64), agent=np.asarray(agent)[order].astype(np.int64),
                  pos=pos[order].astype(np.float64), stamp=stamp[order],
                  track_names=np.asarray(names, dtype=str), dt=fmt.target_dt)
