"""The report: the paper's figures for one run, as PNG files and one self-contained HTML page.

Figures (numbered as the paper's): raw accelerometer, gyroscope and magnetometer (5-7); the
dynamics rating and stop/move decision over the reference speed (8); heading of the fused
estimate, the gyro-only baseline and the reference (9); pitch (10); forward speed (11); heading,
speed and position errors (12); and the track on a north/east map with the stops marked.
Each figure draws fewer than 2 × :data:`FIGURE_ROWS` rows of a series (every k-th). Needs matplotlib
(``pip install 'fuzzynav[plot]'``).
"""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.atomic import atomic_path, write_text_atomic
from fuzzynav.errors import FuzzynavError
from fuzzynav.runs import intervals

#: Rows a figure draws per series, about (a 9-inch figure is about 1,000 pixels wide).
FIGURE_ROWS = 20_000

_COLORS = {"fused": "#1f77b4", "baseline": "#d62728", "reference": "#2ca02c", "truth": "#2ca02c"}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise FuzzynavError("the report needs matplotlib: pip install 'fuzzynav[plot]'") from None
    return plt


def _shade_stops(ax, t: np.ndarray, moving: np.ndarray) -> None:
    for a, b in intervals(moving == 0):
        ax.axvspan(t[a], t[b], color="0.85", lw=0, zorder=0)


def _degrees_wrapped(angle: np.ndarray) -> np.ndarray:
    """Heading in degrees in [0, 360) with NaN at the wraps, so lines do not jump across."""
    deg = np.mod(np.degrees(angle), 360.0)
    out = deg.astype(float).copy()
    jumps = np.flatnonzero(np.abs(np.diff(deg)) > 180.0)
    out[jumps] = np.nan
    return out


def _step(rows: int) -> int:
    """Every how many rows a figure draws: fewer than 2 × :data:`FIGURE_ROWS` of them."""
    return max(1, rows // FIGURE_ROWS)


def _decimated(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.iloc[:: _step(len(frame))]


def _place(
    fig, *, left: float = 0.85, right: float = 0.2, top: float = 0.35, bottom: float = 0.5
) -> None:
    """Margins around the axes (inches): room for the tick labels, the axis labels and the
    title, so that a figure is drawn once (``bbox_inches="tight"`` draws it twice, to measure)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        hspace=0.12,
    )


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return path


def write_report(
    directory: str | os.PathLike[str],
    log,
    result,
    *,
    evaluation=None,
    truth: pd.DataFrame | None = None,
    title: str = "fuzzynav report",
    truth_scores: tuple | None = None,
) -> list[Path]:
    """Write the figures (PNG) and ``report.html`` into ``directory``; return the paths.

    ``truth_scores`` = (fused, baseline, where compared), :class:`fuzzynav.metrics.Metrics` against
    a simulated truth, adds their table to the page."""
    plt = _pyplot()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    est, base = _decimated(result.estimates), _decimated(result.baseline)
    truth = None if truth is None else _decimated(truth)
    step = _step(len(log.t))
    t = est["t"].to_numpy()
    moving = est["moving"].to_numpy()
    figures: list[tuple[str, str, Path]] = []

    def figure(name: str, caption: str, rows: int = 1, height: float = 3.2, right: float = 0.2):
        fig, axes = plt.subplots(rows, 1, figsize=(9, height * rows), sharex=True, squeeze=False)
        _place(fig, right=right)
        return fig, axes[:, 0], name, caption

    def done(fig, name: str, caption: str) -> None:
        path = _save(fig, directory / f"{name}.png")
        plt.close(fig)
        figures.append((name, caption, path))

    for name, caption, values, unit, labels in (
        (
            "fig5_accelerometer",
            "Fig. 5 - raw accelerometer (body axes)",
            log.acc,
            "m/s²",
            ("f_x", "f_y", "f_z"),
        ),
        (
            "fig6_gyroscope",
            "Fig. 6 - raw gyroscope (body axes)",
            log.gyr,
            "rad/s",
            ("ω_x", "ω_y", "ω_z"),
        ),
        (
            "fig7_magnetometer",
            "Fig. 7 - raw magnetometer (body axes)",
            log.mag,
            "µT",
            ("m_x", "m_y", "m_z"),
        ),
    ):
        if values is None:
            continue
        fig, axes, *_ = figure(name, caption, rows=3, height=1.8)
        for k, ax in enumerate(axes):
            _shade_stops(ax, t, moving)
            ax.plot(log.t[::step], values[::step, k], lw=0.6, color="0.2")
            ax.set_ylabel(f"{labels[k]} ({unit})")
        axes[-1].set_xlabel("time (s)")
        axes[0].set_title(caption + " - grey: detected stops")
        done(fig, name, caption)

    fig, axes, name, caption = figure(
        "fig8_dynamics", "Fig. 8 - vehicle dynamics identification", right=0.8
    )
    ax = axes[0]
    ax.plot(t, est["rating"], lw=0.8, color=_COLORS["fused"], label="dynamics rating")
    ax.step(t, moving, lw=1.0, color="k", where="post", label="decision (1 moving, 0 stopped)")
    ax.set_ylim(-0.05, 1.1)
    ax.set_ylabel("rating / decision")
    speed_ref = _speed_reference(log, truth)
    if speed_ref is not None:
        right = ax.twinx()
        right.plot(
            speed_ref[0], speed_ref[1], color=_COLORS["reference"], lw=0.8, label="reference speed"
        )
        right.set_ylabel("reference speed (m/s)")
        right.legend(loc="upper right", fontsize=8)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_title(caption)
    done(fig, name, caption)

    fig, axes, name, caption = figure("fig9_heading", "Fig. 9 - heading")
    ax = axes[0]
    _shade_stops(ax, t, moving)
    ax.plot(
        t,
        _degrees_wrapped(base["yaw"].to_numpy()),
        color=_COLORS["baseline"],
        lw=0.8,
        label="gyro only (no aid)",
    )
    ax.plot(
        t, _degrees_wrapped(est["yaw"].to_numpy()), color=_COLORS["fused"], lw=1.0, label="fused"
    )
    if evaluation is not None:
        s = evaluation.series
        ax.plot(
            s["t"],
            _degrees_wrapped(s["heading_ref"].to_numpy()),
            ".",
            ms=2.5,
            color=_COLORS["reference"],
            label="reference (GNSS course, held when stopped)",
        )
    elif truth is not None:
        ax.plot(
            truth["t"],
            _degrees_wrapped(truth["yaw"].to_numpy()),
            color=_COLORS["truth"],
            lw=0.8,
            label="truth",
        )
    ax.set_ylim(0, 360)
    ax.set_ylabel("heading (deg from north)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(caption)
    done(fig, name, caption)

    fig, axes, name, caption = figure("fig10_pitch", "Fig. 10 - pitch")
    ax = axes[0]
    _shade_stops(ax, t, moving)
    fused_pitch = np.degrees(est["pitch"].to_numpy())
    ax.plot(
        t,
        np.degrees(base["pitch"].to_numpy()),
        color=_COLORS["baseline"],
        lw=0.8,
        label="gyro only (no aid)",
    )
    ax.plot(t, fused_pitch, color=_COLORS["fused"], lw=1.0, label="fused")
    if truth is not None:
        ax.plot(
            truth["t"], np.degrees(truth["pitch"]), color=_COLORS["truth"], lw=0.8, label="truth"
        )
    span = max(5.0, 2.0 * float(np.nanmax(np.abs(fused_pitch))))
    ax.set_ylim(-span, span)
    ax.set_ylabel("pitch (deg)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.set_title(caption + " (gyro-only clipped to the fused range)")
    done(fig, name, caption)

    fig, axes, name, caption = figure("fig11_speed", "Fig. 11 - forward speed")
    ax = axes[0]
    _shade_stops(ax, t, moving)
    ax.plot(t, base["speed"], color=_COLORS["baseline"], lw=0.8, label="gyro only (no aid)")
    ax.plot(t, est["speed"], color=_COLORS["fused"], lw=1.0, label="fused")
    if speed_ref is not None:
        ax.plot(speed_ref[0], speed_ref[1], color=_COLORS["reference"], lw=0.8, label="reference")
    top = max(
        float(np.nanmax(est["speed"])),
        float(np.nanmax(speed_ref[1])) if speed_ref is not None else 0.0,
    )
    ax.set_ylim(-1.0, 1.3 * top + 1.0)
    ax.set_ylabel("speed (m/s)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.set_title(caption + " (gyro-only clipped)")
    done(fig, name, caption)

    if evaluation is not None:
        s = evaluation.series
        fig, axes, name, caption = figure(
            "fig12_errors",
            "Fig. 12 - heading, speed and position errors (fused, 1 Hz)",
            rows=3,
            height=2.0,
        )
        for ax, column, label, scale in (
            (axes[0], "heading_error", "heading error (deg)", 180.0 / np.pi),
            (axes[1], "speed_error", "speed error (m/s)", 1.0),
            (axes[2], "position_error", "2D position error (m)", 1.0),
        ):
            _shade_stops(ax, t, moving)
            ax.plot(s["t"], s[column] * scale, color=_COLORS["fused"], lw=0.9)
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_ylabel(label)
        axes[-1].set_xlabel("time (s)")
        axes[0].set_title(caption)
        done(fig, name, caption)

    fig, ax = plt.subplots(figsize=(7, 7))
    _place(fig, left=0.9)
    if evaluation is not None:
        s = evaluation.series
        ax.plot(
            s["east_ref"], s["north_ref"], color=_COLORS["reference"], lw=1.5, label="reference"
        )
        extent = np.concatenate([s["east_ref"], s["north_ref"]])
        if evaluation.odometry is not None:
            odo = evaluation.odometry
            ax.plot(
                odo["east"],
                odo["north"],
                color=_COLORS["reference"],
                lw=1.0,
                ls="--",
                label="the vehicle's odometry (rotated onto the reference)",
            )
    elif truth is not None:
        ax.plot(truth["east"], truth["north"], color=_COLORS["truth"], lw=1.5, label="truth")
        extent = np.concatenate([truth["east"], truth["north"]])
    else:
        extent = np.concatenate([est["east"], est["north"]])
    ax.plot(est["east"], est["north"], color=_COLORS["fused"], lw=1.0, label="fused")
    ax.plot(
        base["east"], base["north"], color=_COLORS["baseline"], lw=0.8, label="gyro only (clipped)"
    )
    for k, (a, _) in enumerate(intervals(moving == 0)):
        ax.plot(
            est["east"].iloc[a],
            est["north"].iloc[a],
            "ks",
            ms=6,
            label="detected stops" if k == 0 else None,
        )
    ax.plot(0, 0, "k^", ms=8, label="start")
    lo, hi = float(np.nanmin(extent)), float(np.nanmax(extent))
    margin = 0.25 * (hi - lo) + 20.0
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(lo - margin, hi + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.legend(fontsize=8)
    ax.set_title("Track (north/east, origin at the first sample)")
    ax.grid(alpha=0.3)
    done(fig, "track", "Track on a north/east map with the stops")

    page = _html(title, figures, result, evaluation, log.metadata.description, truth_scores)
    report = directory / "report.html"
    write_text_atomic(report, page)
    return [path for *_, path in figures] + [report]


def _comparison_table(heading: str, rows: list[tuple[str, str]], fused: dict, base: dict) -> str:
    """An h2 and a table of ``rows`` (label, key): fused beside gyro-only ("-" without it)."""
    cells = [
        f"<h2>{html.escape(heading)}</h2>",
        "<table><tr><th></th><th>fused</th><th>gyro only</th></tr>",
    ]
    for label, key in rows:
        other = f"{base[key]:.3f}" if base else "-"
        cells.append(f"<tr><td>{label}</td><td>{fused[key]:.3f}</td><td>{other}</td></tr>")
    return "".join(cells) + "</table>"


def _speed_reference(log, truth) -> tuple[np.ndarray, np.ndarray] | None:
    if log.speed_reference is not None:
        return log.speed_reference["t"].to_numpy(), log.speed_reference["speed"].to_numpy()
    if log.reference is not None and "speed" in log.reference:
        return log.reference["t"].to_numpy(), log.reference["speed"].to_numpy()
    if truth is not None:
        return truth["t"].to_numpy(), truth["speed"].to_numpy()
    return None


def _html(title: str, figures, result, evaluation, description: str = "", truth_scores=None) -> str:
    from fuzzynav.estimator.settings import settings_toml

    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1000px;margin:auto;padding:1em}"
        "table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "th:first-child,td:first-child{text-align:left}img{max-width:100%}pre{background:#f6f6f6;"
        "padding:1em;overflow:auto;font-size:80%}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if description:
        parts.append(f"<p>Read as: {html.escape(description)}.</p>")
    if evaluation is not None:
        fused = evaluation.fused.as_dict()
        base = evaluation.baseline.as_dict() if evaluation.baseline else {}
        rows = [
            ("heading error mean (deg)", "heading_mean_deg"),
            ("heading error std (deg)", "heading_std_deg"),
            ("heading error RMS (deg)", "heading_rms_deg"),
            ("speed error mean (m/s)", "speed_mean"),
            ("speed error std (m/s)", "speed_std"),
            ("final 2D position error (m)", "final_position"),
            ("final position / distance (%)", "final_position_percent"),
        ]
        parts.append(
            _comparison_table(
                f"Against the reference (GNSS course and position, {evaluation.speed_source})",
                rows,
                fused,
                base,
            )
        )
        st = evaluation.stops
        parts.append(
            f"<p>Stops against the {html.escape(evaluation.speed_source)}: "
            f"{html.escape(st.summary())}.</p>"
        )
        if st.per_stop:
            parts.append(
                "<table><tr><th>reference stop</th><th>from (s)</th><th>to (s)</th>"
                "<th>found</th><th>detected (%)</th></tr>"
            )
            for k, (a, b, hit, share) in enumerate(st.per_stop, start=1):
                parts.append(
                    f"<tr><td>{k}</td><td>{a:.1f}</td><td>{b:.1f}</td>"
                    f"<td>{'yes' if hit else 'no'}</td><td>{100 * share:.0f}</td></tr>"
                )
            parts.append("</table>")
    if truth_scores is not None:
        fused, base, compared = truth_scores
        parts.append(
            _comparison_table(
                f"Against the simulated truth ({compared})",
                [
                    ("heading error mean (deg)", "heading_mean_deg"),
                    ("heading error std (deg)", "heading_std_deg"),
                    ("pitch error mean (deg)", "pitch_mean_deg"),
                    ("pitch error std (deg)", "pitch_std_deg"),
                    ("roll error std (deg)", "roll_std_deg"),
                    ("speed error mean (m/s)", "speed_mean"),
                    ("speed error std (m/s)", "speed_std"),
                    ("final 2D position error (m)", "final_position"),
                ],
                fused.as_dict(),
                base.as_dict(),
            )
        )
    parts.append(_integrity_section(result))
    if result.notes:
        parts.append(
            "<h2>Notes</h2><ul>"
            + "".join(f"<li>{html.escape(n)}</li>" for n in result.notes)
            + "</ul>"
        )
    parts.append("<h2>Figures</h2>")
    for _, caption, path in figures:
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        parts.append(
            f"<h3>{html.escape(caption)}</h3>"
            f"<img alt='{html.escape(caption)}' src='data:image/png;base64,{data}'>"
        )
    parts.append(
        "<h2>Settings used</h2><pre>" + html.escape(settings_toml(result.settings)) + "</pre>"
    )
    parts.append("</body></html>")
    return "\n".join(parts)


def _integrity_section(result) -> str:
    """What the integrity checks found: rejected stops with their reasons, flagged time."""
    rejected = result.stops[result.stops["rejected_because"] != ""]
    rows = "".join(
        f"<tr><td>{r.t_start:.1f}</td><td>{r.t_end:.1f}</td>"
        f"<td>{html.escape(r.rejected_because)}</td></tr>"
        for r in rejected.itertuples()
    )
    flagged = result.integrity.get("flagged_s", {})
    items = "".join(
        f"<li>{html.escape(what)}: {seconds:.1f} s</li>"
        for what, seconds in flagged.items()
        if seconds
    )
    text = "<h2>Integrity</h2>"
    text += (
        "<p>Candidate stops rejected by the physical checks (their samples count as moving):</p>"
        f"<table><tr><th>start (s)</th><th>end (s)</th><th>why</th></tr>{rows}</table>"
        if rows
        else "<p>Every candidate stop passed the physical checks.</p>"
    )
    text += f"<ul>{items}</ul>" if items else "<p>No sample flagged (quality 0 throughout).</p>"
    return text


def write_report_apart(directory: str | os.PathLike[str], *args, **kwargs) -> list[Path]:
    """:func:`write_report` in a child process: its figures' memory (matplotlib keeps some
    100 MB) is then not added to the run's, whose estimator holds its own (a log read in parts
    promises a bounded peak). The arguments go over in a pickle beside the report, removed
    after.

    Raises
    ------
    FuzzynavError
        The child failed; its last line says why.
    """
    import pickle
    import subprocess
    import sys
    import tempfile

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=".report.", suffix=".pickle", dir=directory)
    path = Path(name)
    try:
        with os.fdopen(fd, "wb") as handle:
            pickle.dump((directory, args, kwargs), handle, protocol=pickle.HIGHEST_PROTOCOL)
        done = subprocess.run(
            [sys.executable, "-m", "fuzzynav.report", str(path)],
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            raise FuzzynavError(f"the report could not be drawn: {last}")
        return [Path(line) for line in done.stdout.splitlines() if line]
    finally:
        path.unlink(missing_ok=True)


if __name__ == "__main__":  # write_report_apart's child
    import pickle
    import sys

    with open(sys.argv[1], "rb") as _handle:
        _directory, _args, _kwargs = pickle.load(_handle)
    for _path in write_report(_directory, *_args, **_kwargs):
        print(_path)
