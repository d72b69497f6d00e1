"""What ``drmpc learn`` writes: the tables, the figures and the report of a :class:`LogLearning`.

Files (times in seconds from the log's first sample):

* ``alpha.csv``: ``t, alpha_1, ..., alpha_p``, one row per learner step (the interface other
  tools read); ``alpha.parquet``: the same with the ``segment`` of each step;
* ``radius.csv`` / ``radius.parquet``: ``t, window, radius, eps, gamma, H``, once per MPC
  period of each segment (metres; ``gamma`` is dimensionless);
* ``changes.csv`` / ``changes.parquet``: ``t, window`` of every detected change (the window's
  length after the learner dropped the older part);
* ``segments.csv``: ``segment, start, end, transitions, resampled`` (a gap starts a segment);
* ``summary.json``: inputs, settings, counts, the final alpha, the gaps and the notes;
* ``alpha.png``, ``radius.png``, ``path.png`` and ``report.md``, ``report.html`` (one
  self-contained page: inline style, figures as data URIs, nothing fetched).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from importlib.resources import files
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow as pa
from pyarrow import csv

from scenarios.logs.learn import LogLearning
from scenarios.loop.result import jsonable

__all__ = ["FIGURE_POINTS", "draw_figures", "write_learning_outputs"]

FIGURE_POINTS = 4000
"""A curve of the figures is drawn through at most about this many points (every k-th step)."""


def _frames(res: LogLearning) -> dict:
    alpha = pd.DataFrame({"t": res.t, **{f"alpha_{i + 1}": res.alpha[:, i]
                                         for i in range(res.p)}})
    radius = pd.DataFrame({"t": res.radius_t, "window": res.window, "radius": res.radius,
                           "eps": res.eps, "gamma": res.gamma, "H": res.H})
    changes = pd.DataFrame({"t": res.change_t, "window": res.change_window})
    segments = pd.DataFrame(res.segments)
    segments.insert(0, "segment", np.arange(len(segments)))
    return {"alpha": alpha, "radius": radius, "changes": changes, "segments": segments}


def write_csv(frame, path: Path) -> None:
    """Write a table of numbers as CSV: an unquoted header, floats that read back exactly.

    pyarrow's writer (about 10 times faster than pandas' on 600,000 rows); NaN is ``nan``.
    """
    table = pa.Table.from_pandas(frame, preserve_index=False)
    with open(path, "wb") as f:
        f.write((",".join(frame.columns) + "\n").encode())
        if len(frame):
            csv.write_csv(table, f, csv.WriteOptions(include_header=False))


def summary(res: LogLearning) -> dict:
    """Return the contents of ``summary.json`` (plain JSON values)."""
    lr = res.robot.learner
    return jsonable({
        "log": res.source, "robot_file": str(res.robot.path), "samples": res.n_samples,
        "learner_steps": int(len(res.t)), "h": res.robot.timing.h,
        "mpc_period": res.robot.timing.mpc_period, "r": res.robot.robot.r,
        "R": res.robot.robot.R, "T0": lr.T0, "mode": lr.mode, "beta": lr.beta,
        "sigma": res.robot.sigma, "max_gap": res.max_gap,
        "gaps": [list(g) for g in res.gaps], "segments": res.segments,
        "changes": res.change_t.tolist(), "final_alpha": res.alpha[-1].tolist(),
        "final_radius": float(res.radius[-1]) if len(res.radius) else None,
        "notes": list(res.notes)})


def _stride(n: int) -> int:
    return max(1, n // FIGURE_POINTS)


def draw_figures(res: LogLearning) -> dict:
    """Draw the report's figures: ``{"alpha": fig, "radius": fig, "path": fig}``."""
    figs = {}
    s = _stride(len(res.t))
    fig, ax = plt.subplots(figsize=(8, 3.8), layout="constrained")
    for i in range(res.p):
        ax.plot(res.t[::s], res.alpha[::s, i], lw=1.3, label=f"alpha_{i + 1}")
    _marks(ax, res)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("weight")
    ax.set_title("alpha learned from the log")
    ax.legend(fontsize=8, ncol=4)
    figs["alpha"] = fig
    fig, ax = plt.subplots(figsize=(8, 3.4), layout="constrained")
    ok = np.isfinite(res.radius) & (res.radius > 0)
    if ok.any():
        ax.semilogy(res.radius_t[ok], 1e3 * res.radius[ok], label="eps_hat (one step)")
        ok_e = np.isfinite(res.eps) & (res.eps > 0)
        ax.semilogy(res.radius_t[ok_e], 1e3 * res.eps[ok_e], ls="--", label="eps (Lemma)")
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no finite radius (the window never identified alpha)",
                ha="center", va="center", transform=ax.transAxes)
    _marks(ax, res)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("radius (mm)")
    ax.set_title("ambiguity radius, once per MPC period")
    figs["radius"] = fig
    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    for seg in np.unique(res.segment):
        mine = np.nonzero(res.segment == seg)[0][::s]
        ax.plot(res.position[mine, 0], res.position[mine, 1], lw=1.3,
                label=f"segment {seg}" if len(res.segments) > 1 else "path")
    if len(res.change_t):
        at = np.searchsorted(res.t, res.change_t)
        at = np.clip(at, 0, len(res.t) - 1)
        ax.plot(res.position[at, 0], res.position[at, 1], "kx", label="change detected")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("the recorded path")
    ax.legend(fontsize=8)
    figs["path"] = fig
    return figs


def _marks(ax, res: LogLearning) -> None:
    for tc in res.change_t:
        ax.axvline(tc, color="k", ls=":", lw=1)
    for a, b in res.gaps:
        ax.axvspan(a, b, color="0.85", lw=0)


def _report_lines(res: LogLearning, info: dict) -> list[str]:
    lr = res.robot.learner
    a = res.alpha[-1]
    lines = [
        f"Log {res.source}: {res.n_samples} samples, {len(res.t)} learner steps of h = "
        f"{res.robot.timing.h:g} s ({res.t[-1]:.3f} s of data), robot file "
        f"{res.robot.path} (r = {res.robot.robot.r:g} m, R = {res.robot.robot.R:g} m; "
        f"learner mode {lr.mode}, T0 = {lr.T0}, beta = {lr.beta:g}, sigma = "
        f"{res.robot.sigma:.4g} m).",
        *res.notes,
        f"Final alpha = ({', '.join(f'{v:.4f}' for v in a)}); "
        + (f"final radius eps_hat = {1e3 * res.radius[-1]:.3f} mm." if len(res.radius)
           else "no radius was computed (no segment lasted an MPC period)."),
    ]
    if res.gaps:
        lines.append(f"{len(res.gaps)} gap(s) longer than {res.max_gap:g} s: "
                     + "; ".join(f"{a:.3f} s to {b:.3f} s" for a, b in res.gaps[:20])
                     + ". At each gap the learner's window was emptied (reset): the "
                     "transition across the gap is not used, and the estimate after it "
                     "rests on the data after it only.")
    else:
        lines.append(f"No gap (no interval longer than {res.max_gap:g} s).")
    if len(res.change_t):
        lines.append(f"{len(res.change_t)} change(s) detected, at "
                     + ", ".join(f"{t:.3f} s" for t in res.change_t[:30])
                     + ": the learner dropped the window's older part there.")
    else:
        lines.append("No change detected.")
    return lines


def write_learning_outputs(res: LogLearning, directory: str | Path, *,
                           figures: bool = True) -> list[str]:
    """Write every output of ``drmpc learn`` into ``directory`` (which must exist).

    Parameters
    ----------
    res : LogLearning
    directory : str or pathlib.Path
    figures : bool
        Also draw the PNG figures (the report then embeds them).

    Returns
    -------
    list of str
        The names of the files written.
    """
    directory = Path(directory)
    frames = _frames(res)
    written = []
    write_csv(frames["alpha"], directory / "alpha.csv")
    alpha_pq = frames["alpha"].assign(segment=res.segment)
    alpha_pq.to_parquet(directory / "alpha.parquet", index=False)
    written += ["alpha.csv", "alpha.parquet"]
    for name in ("radius", "changes"):
        write_csv(frames[name], directory / f"{name}.csv")
        frames[name].to_parquet(directory / f"{name}.parquet", index=False)
        written += [f"{name}.csv", f"{name}.parquet"]
    frames["segments"].to_csv(directory / "segments.csv", index=False)
    info = summary(res)
    (directory / "summary.json").write_text(json.dumps(info, indent=2))
    written += ["segments.csv", "summary.json"]
    pngs: dict[str, bytes] = {}
    if figures:
        for name, fig in draw_figures(res).items():
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=90)
            plt.close(fig)
            pngs[name] = buffer.getvalue()
            (directory / f"{name}.png").write_bytes(pngs[name])
            written.append(f"{name}.png")
    lines = _report_lines(res, info)
    (directory / "report.md").write_text(_markdown(lines, frames, pngs), encoding="utf-8")
    (directory / "report.html").write_text(_html(lines, frames, pngs), encoding="utf-8")
    written += ["report.md", "report.html"]
    return written


CAPTIONS = {
    "alpha": "alpha after every learner step; dotted lines: changes detected; grey: gaps.",
    "radius": "radius eps_hat = eps + gamma H of the one-step ambiguity set (and the Lemma's "
              "eps), once per MPC period.",
    "path": "the recorded positions, by segment; crosses: where changes were detected.",
}


def _table_md(frame, limit: int = 30) -> list[str]:
    if frame.empty:
        return ["(none)"]
    head = "| " + " | ".join(frame.columns) + " |"
    out = [head, "|" + "---|" * len(frame.columns)]
    for row in frame.head(limit).itertuples(index=False):
        out.append("| " + " | ".join(_fmt(v) for v in row) + " |")
    if len(frame) > limit:
        out.append(f"\n({len(frame) - limit} more rows in the CSV file)")
    return out


def _fmt(v) -> str:
    if isinstance(v, float | np.floating):
        return "–" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def _markdown(lines: list[str], frames: dict, pngs: dict) -> str:
    out = ["# drmpc learn: the road learned from a log", ""]
    out += [f"{line}\n" for line in lines]
    for name in pngs:
        out += [f"![{name}]({name}.png)", "", CAPTIONS[name], ""]
    out += ["## Segments", "", *_table_md(frames["segments"]), "", "## Changes detected", "",
            *_table_md(frames["changes"]), "",
            "Files: alpha.csv (t, alpha_1..alpha_p, one row per learner step), "
            "alpha.parquet, radius.csv/.parquet, changes.csv/.parquet, segments.csv, "
            "summary.json.", ""]
    return "\n".join(out)


def _html(lines: list[str], frames: dict, pngs: dict) -> str:
    css = files("scenarios.reporting").joinpath("templates/report.css").read_text(encoding="utf-8")
    esc = html.escape
    body = [f"<p>{esc(line)}</p>" for line in lines]
    for name, png in pngs.items():
        uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
        body.append(f'<figure><img src="{uri}" alt="{esc(name)}"><figcaption>'
                    f"{esc(CAPTIONS[name])}</figcaption></figure>")
    for title, key in (("Segments", "segments"), ("Changes detected", "changes")):
        frame = frames[key]
        body.append(f"<h2>{esc(title)}</h2>")
        if frame.empty:
            body.append("<p>(none)</p>")
            continue
        rows = "".join("<tr>" + "".join(f"<td>{esc(_fmt(v))}</td>" for v in r) + "</tr>"
                       for r in frame.head(200).itertuples(index=False))
        heads = "".join(f"<th>{esc(str(c))}</th>" for c in frame.columns)
        body.append(f"<table><thead><tr>{heads}</tr></thead><tbody>{rows}</tbody></table>")
    body.append('<p class="files">Beside this page: <a href="alpha.csv">alpha.csv</a>, '
                '<a href="radius.csv">radius.csv</a>, <a href="changes.csv">changes.csv</a>, '
                '<a href="segments.csv">segments.csv</a>, <a href="summary.json">summary.json'
                "</a> (and the Parquet twins).</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            "<title>drmpc learn report</title>\n<link rel=\"icon\" href=\"data:,\">\n"
            f"<style>\n{css}\n</style>\n</head>\n<body>\n<header><h1>drmpc learn: the road "
            "learned from a log</h1></header>\n<main>\n" + "\n".join(body)
            + "\n</main>\n</body>\n</html>\n")
