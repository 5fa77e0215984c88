# Copyright 2026 gr-bistatic authors
# SPDX-License-Identifier: GPL-3.0-or-later
"""The report: the paper's figures and table, from track CSVs and the truth.

:func:`write_report` writes ``report.md`` and PNG figures into a directory:

* ``trajectory_<trajectory>.png``: every method's track over the truth (paper Fig. 7);
* ``cdf_<trajectory>.png``: CDF of the position error of every method (Fig. 8);
* ``doppler_<trajectory>.png``: Doppler versus time per receiver, proposed
  ("paper" track) versus baseline ("baseline" track), with the truth (Fig. 6);
* ``spectrogram_<receiver>.png``: the detector's time-Doppler raster (Fig. 5);
* a table of p50 / p90 / max per case with the paper's p90 beside ours.

Figures are drawn with matplotlib's Agg canvas through the object API (no
pyplot, so no global backend state: safe inside a Qt flowgraph process).
"""

import logging
import math
import os
import re

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import evaluate as ev

log = logging.getLogger(__name__)


class ReportError(ValueError):
    """Bad report input (unreadable raster, malformed case); one line."""


# The paper's 90th percentiles (section V and the introduction), by method and
# trajectory; None for "any trajectory".
PAPER_P90 = {
    ("paper", None): "0.5 m",
    ("paper-aoa-start", None): "1.1 m (1.2 m in the intro)",
    ("baseline", "triangle"): "\"significant\" (no figure)",
    ("baseline", None): "not given",
    ("aoa", "u-shape"): "1.2 m",
    ("aoa", "triangle"): "1.3 m",
}

METHOD_NAMES = {
    "paper": "Proposed, known start",
    "paper-aoa-start": "Proposed, start from AoA",
    "baseline": "Baseline (highest peak), known start",
    "aoa": "AoA triangulation",
    "fusion": "Fusion EKF (ours)",
    "fusion-aoa-start": "Fusion EKF (ours), start from AoA",
}
METHOD_ORDER = ["paper", "paper-aoa-start", "baseline", "aoa", "fusion", "fusion-aoa-start"]
METHOD_COLORS = {
    "paper": "#1f77b4", "paper-aoa-start": "#ff7f0e", "baseline": "#d62728",
    "aoa": "#7f7f7f", "fusion": "#2ca02c", "fusion-aoa-start": "#17becf",
}
_EXTRA_COLORS = ["#9467bd", "#8c564b", "#e377c2", "#bcbd22"]
# Spellings of the same cases ("<method>-<start>", start "scenario" = known).
METHOD_ALIASES = {
    "paper-scenario": "paper", "paper-known": "paper", "paper-aoa": "paper-aoa-start",
    "baseline-scenario": "baseline", "baseline-known": "baseline",
    "baseline-aoa": "baseline-aoa-start", "aoa-aoa": "aoa", "aoa-scenario": "aoa",
    "fusion-scenario": "fusion", "fusion-known": "fusion", "fusion-aoa": "fusion-aoa-start",
}
TRAJECTORY_NAMES = {"u-shape": "U-shaped", "triangle": "Triangle"}
TRUTH_STYLE = {"color": "black", "linewidth": 2.2, "alpha": 0.35, "label": "Ground truth"}


def _slug(s):
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", str(s)).strip("-") or "x"


def _traj_name(t):
    return TRAJECTORY_NAMES.get(t, str(t))


def _method_key(m):
    return (METHOD_ORDER.index(m) if m in METHOD_ORDER else len(METHOD_ORDER), str(m))


_extra_color_of = {}  # methods beyond METHOD_COLORS keep one colour across figures


def _color(method):
    if method in METHOD_COLORS:
        return METHOD_COLORS[method]
    if method not in _extra_color_of:
        _extra_color_of[method] = _EXTRA_COLORS[len(_extra_color_of) % len(_EXTRA_COLORS)]
    return _extra_color_of[method]


def paper_p90(trajectory, method):
    """The paper's p90 for a case as text, or an em dash when it has none."""
    for key in ((method, trajectory), (method, None)):
        if key in PAPER_P90:
            return PAPER_P90[key]
    return "—"


def _save(fig, path):
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=130)
    return path


def _figure(w=6.4, h=4.8):
    fig = Figure(figsize=(w, h), layout="constrained")
    return fig


# ---------------------------------------------------------------- cases ----

def _check_cases(cases):
    if not cases:
        raise ReportError("write_report: no cases given")
    out = []
    for i, c in enumerate(cases):
        missing = [k for k in ("trajectory", "method", "track_csv", "truth_csv") if k not in c]
        if missing:
            raise ReportError(f"write_report: case {i} lacks {', '.join(missing)}")
        c = dict(c)
        c["method"] = METHOD_ALIASES.get(c["method"], c["method"])
        c.setdefault("label", METHOD_NAMES.get(c["method"], str(c["method"])))
        out.append(c)
    return out


def _scenario_receivers(path):
    """The receiver dicts of the scenario.yml beside a truth CSV (evaluate without a replay)."""
    from . import scenario as scn
    return scn.read_scenario(os.fspath(path)).receivers


def _doppler_point(r):
    """Where a receiver's measured Doppler belongs: its array's centre, as for the tracker."""
    from . import geometry
    arr, m = r.get("array"), int(r.get("num_elements") or 1)
    if arr and m > 1:
        return geometry.array_centre(r["position_m"], m, float(arr["spacing_m"]),
                                     float(arr.get("axis_deg", 0.0)))
    return np.asarray(r["position_m"], float)


def _truth_doppler(truth, receivers):
    """Bistatic Doppler of the truth trajectory per receiver: {rx: (t, f_hz)}.

    f = -(1/lambda) d/dt(|p - tx| + |p - rx|), rx the array centre, differentiated
    numerically on the 10 ms truth grid (central differences).
    """
    from . import geometry
    t = truth["time_s"]
    p = np.column_stack([truth["x_m"], truth["y_m"]])
    out = {}
    for r in receivers:
        if not r.get("carrier_hz"):
            log.warning("receiver %s: no carrier_hz, no truth Doppler", r.get("name"))
            continue
        lam = geometry.wavelength_m(float(r["carrier_hz"]))
        rng = geometry.bistatic_range_m(p, np.asarray(r["illuminator_m"], float), _doppler_point(r))
        out[r["name"]] = (t, -np.gradient(rng, t) / lam)
    return out


# -------------------------------------------------------------- figures ----

def plot_trajectories(path, trajectory, cases, truth, receivers=None):
    """Every method's track over the truth for one trajectory."""
    fig = _figure(6.4, 5.6)
    ax = fig.add_subplot()
    ax.plot(truth["x_m"], truth["y_m"], **TRUTH_STYLE)
    ax.plot(truth["x_m"][0], truth["y_m"][0], "o", color="black", ms=7, mfc="none",
            label="Truth start")
    for c in sorted(cases, key=lambda c: _method_key(c["method"])):
        r = c["result"]
        col = _color(c["method"])
        if c["method"] == "aoa":
            # Triangulation fixes are independent points: show them as points.
            ax.plot(r["x_m"], r["y_m"], ".", color=col, ms=3, alpha=0.6, label=c["label"])
        else:
            ax.plot(r["x_m"], r["y_m"], "-", color=col, lw=1.3, label=c["label"])
            ax.plot(r["x_m"][0], r["y_m"][0], "^", color=col, ms=6)
    if receivers:
        # Only the receivers close to the track: farther ones (and the eNBs,
        # ~200 m away) would shrink the trajectory to a dot.
        xs = np.concatenate([truth["x_m"]] + [c["result"]["x_m"] for c in cases])
        ys = np.concatenate([truth["y_m"]] + [c["result"]["y_m"] for c in cases])
        span = max(np.ptp(xs), np.ptp(ys), 1.0)
        cx, cy = np.mean(xs), np.mean(ys)
        for rcv in receivers:
            px, py = rcv["position_m"]
            if abs(px - cx) < span and abs(py - cy) < span:
                ax.plot(px, py, "s", color="#444444", ms=7)
                ax.annotate(rcv["name"], (px, py), textcoords="offset points",
                            xytext=(5, 5), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{_traj_name(trajectory)} trajectory: reconstruction vs truth")
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def plot_cdfs(path, trajectory, cases):
    """Empirical CDF of the position error of every method for one trajectory."""
    fig = _figure(6.4, 4.4)
    ax = fig.add_subplot()
    emax = 0.0
    for c in sorted(cases, key=lambda c: _method_key(c["method"])):
        e = np.sort(c["result"]["error_m"])
        p = np.arange(1, e.size + 1) / e.size
        ax.step(np.concatenate([[0.0], e]), np.concatenate([[0.0], p]), where="post",
                color=_color(c["method"]), lw=1.5,
                label=f"{c['label']} (p90 {c['result']['p90_m']:.2f} m)")
        emax = max(emax, np.percentile(e, 99))
    ax.axhline(0.9, color="black", lw=0.8, ls=":")
    ax.text(0.0, 0.905, " 90 %", fontsize=8, va="bottom")
    ax.set_xlim(0, max(emax * 1.1, 0.1))
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("Tracking error (m)")
    ax.set_ylabel("CDF")
    ax.set_title(f"{_traj_name(trajectory)} trajectory: CDF of the tracking error")
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, path)


def plot_doppler(path, trajectory, proposed, baseline, truth_dop=None):
    """Doppler vs time per receiver: proposed (paper track) vs baseline, truth."""
    receivers = sorted(set(proposed["doppler_hz"] if proposed else ())
                       | set(baseline["doppler_hz"] if baseline else ()))
    if not receivers:
        return None
    fig = _figure(7.2, 2.6 * len(receivers) + 0.4)
    axes = fig.subplots(len(receivers), 1, sharex=True, squeeze=False)[:, 0]
    for ax, rx in zip(axes, receivers):
        if truth_dop and rx in truth_dop:
            t, f = truth_dop[rx]
            ax.plot(t, f, color="black", lw=2.2, alpha=0.35, label="Truth")
        if baseline and rx in baseline["doppler_hz"]:
            ax.plot(baseline["time_s"], baseline["doppler_hz"][rx], color=_color("baseline"),
                    lw=0.9, label="Baseline (highest peak)")
        if proposed and rx in proposed["doppler_hz"]:
            ax.plot(proposed["time_s"], proposed["doppler_hz"][rx], color=_color("paper"),
                    lw=1.4, label="Proposed (gap-filled, Kalman)")
        ax.set_ylabel(f"{rx} Doppler (Hz)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("Time (s)")
    axes[0].set_title(f"{_traj_name(trajectory)} trajectory: detected bistatic Doppler")
    return _save(fig, path)


def read_raster(path, num_bins):
    """The detector's raster file as a (rows, num_bins) float32 array (memory-mapped)."""
    if not os.path.isfile(path):
        raise ReportError(f"{path}: raster file not found")
    if int(num_bins) < 1:
        raise ReportError(f"{path}: number of Doppler bins must be >= 1, got {num_bins}")
    size = os.path.getsize(path)
    rows = size // (4 * int(num_bins))
    if rows == 0:
        raise ReportError(f"{path}: raster file holds less than one vector of {num_bins} bins")
    if size % (4 * int(num_bins)):
        log.warning("%s: size %d B is not a whole number of %d-bin vectors; "
                    "ignoring the partial last one", path, size, num_bins)
    return np.memmap(path, dtype=np.float32, mode="r", shape=(rows, int(num_bins)))


def plot_spectrogram(path, raster_path, num_bins, hop_s, window_s, receiver="",
                     truth_dop=None, dynamic_range_db=30.0, max_rows=1500,
                     max_doppler_hz=None, start_s=0.0):
    """Time-Doppler image: row k is the CAF window centred at
    start_s + k*hop_s + window_s/2, bin j is at (j - num_bins//2)/window_s Hz
    (bins centred on 0)."""
    if not (hop_s > 0 and window_s > 0):
        raise ReportError(f"{raster_path}: hop_s and window_s must be > 0")
    r = read_raster(raster_path, num_bins)
    rows = r.shape[0]
    # Max-pool rows so long recordings stay a readable image (peaks survive).
    step = max(1, int(math.ceil(rows / max_rows)))
    n = rows // step * step
    img = np.asarray(r[:n] if n else r, dtype=np.float32)
    if step > 1 and n:
        img = img.reshape(-1, step, r.shape[1]).max(axis=1)
    img = np.where(np.isfinite(img), img, np.nan)
    if not np.any(np.isfinite(img)):
        raise ReportError(f"{raster_path}: raster holds no finite value")
    top = float(np.nanpercentile(img, 99.9))
    df = 1.0 / window_s
    f0 = (-(num_bins // 2) - 0.5) * df
    f1 = (num_bins - num_bins // 2 - 0.5) * df
    t0 = start_s + window_s / 2 - hop_s * step / 2
    t1 = t0 + img.shape[0] * hop_s * step
    fig = _figure(6.4, 4.8)
    ax = fig.add_subplot()
    im = ax.imshow(img.T, origin="lower", aspect="auto", extent=(t0, t1, f0, f1),
                   vmin=top - dynamic_range_db, vmax=top, cmap="viridis",
                   interpolation="nearest")
    if truth_dop is not None:
        t, f = truth_dop
        ax.plot(t, f, color="white", lw=0.8, ls="--", alpha=0.8, label="Truth Doppler")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlim(t0, t1)
    if not max_doppler_hz and truth_dop is not None and np.size(truth_dop[1]):
        # Zoom on the target's Doppler span (the raster spans +-max_doppler_hz).
        max_doppler_hz = max(50.0, 2.0 * float(np.nanmax(np.abs(truth_dop[1]))))
    if max_doppler_hz:
        ax.set_ylim(max(f0, -max_doppler_hz), min(f1, max_doppler_hz))
    else:
        ax.set_ylim(f0, f1)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Bistatic Doppler (Hz)")
    ax.set_title(f"Time-Doppler spectrogram{': ' + receiver if receiver else ''}")
    fig.colorbar(im, ax=ax, label="|R(f)| (dB)")
    return _save(fig, path)


# --------------------------------------------------------------- tables ----

def _fmt(v):
    return f"{v:.2f}"


def results_table(cases):
    """Markdown: one row per case, ours beside the paper's p90."""
    lines = ["| Trajectory | Case | p50 (m) | p90 (m) | max (m) | RMSE (m) | rows | paper p90 |",
             "|---|---|---:|---:|---:|---:|---:|---|"]
    for c in cases:
        r = c["result"]
        lines.append(f"| {_traj_name(c['trajectory'])} | {c['label']} | {_fmt(r['p50_m'])} | "
                     f"**{_fmt(r['p90_m'])}** | {_fmt(r['max_m'])} | {_fmt(r['rmse_m'])} | "
                     f"{r['count']} | {paper_p90(c['trajectory'], c['method'])} |")
    return "\n".join(lines)


def paper_table(cases):
    """Markdown: the paper's four cases (+ ours) as rows, p90 per trajectory: ours / paper."""
    trajs = []
    for c in cases:
        if c["trajectory"] not in trajs:
            trajs.append(c["trajectory"])
    methods = sorted({c["method"] for c in cases}, key=_method_key)
    head = "| Case | " + " | ".join(f"{_traj_name(t)}: ours | paper" for t in trajs) + " |"
    lines = [head, "|---|" + "---:|---|" * len(trajs)]
    for m in methods:
        cells = []
        for t in trajs:
            got = [c for c in cases if c["method"] == m and c["trajectory"] == t]
            cells.append(_fmt(got[0]["result"]["p90_m"]) + " m" if got else "—")
            cells.append(paper_p90(t, m))
        label = METHOD_NAMES.get(m, next(c["label"] for c in cases if c["method"] == m))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# --------------------------------------------------------------- report ----

def spectrograms_from_replay(raster_dir, config, trajectory=None):
    """Spectrogram entries for the rasters replay.py wrote (``<rx>_caf_db.f32``); config: the
    replay's resolved configuration (config.ResolvedConfig), whose detector grid lays them out."""
    det = config.detector
    return [{"receiver": rx.name, "trajectory": trajectory,
             "path": os.path.join(os.fspath(raster_dir), f"{rx.name}_caf_db.f32"),
             "num_bins": det.doppler_bins, "hop_s": det.hop_s, "window_s": det.window_s}
            for rx in config.receivers]


def write_report(out_dir, cases, spectrograms=None, doppler=None, details=False):
    """Write ``out_dir/report.md`` and its PNG figures; return the Markdown's path.

    cases: list of dicts ``{trajectory, method, label (optional), track_csv, truth_csv}``;
        method: "paper" | "paper-aoa-start" | "baseline" | "aoa" | "fusion" |
        "fusion-aoa-start" | anything else (shown under its label); the
        "<method>-scenario" / "<method>-aoa" spellings are accepted too.
        The "paper" and "baseline" tracks also feed the Doppler figure through
        their ``doppler_<receiver>_hz`` columns.
    spectrograms: optional list of dicts ``{receiver, path, num_bins, hop_s, window_s}``
        (optional: ``trajectory`` to overlay that trajectory's truth Doppler,
        ``dynamic_range_db`` (30), ``max_doppler_hz`` (y-axis limit; default
        the raster's span, or twice the truth Doppler's when known, >= 50 Hz),
        ``start_s`` (start of row 0's window, 0)): the detector's float32 raster files.
    doppler: optional dict for the truth Doppler: ``{"receivers": [receiver
        configs]}`` (computed from each truth CSV with geometry.py) and/or
        ``{"truth": {trajectory: {receiver: (time_s, doppler_hz)}}}``.

    details: return ``{"markdown": path, "figures": [paths], "cases": [cases,
        each with its evaluate() "result"], "skipped_spectrograms": [...]}`` instead.
    Raises EvaluationError / ReportError (one line) on bad input.
    """
    cases = _check_cases(cases)
    os.makedirs(out_dir, exist_ok=True)
    doppler = doppler or {}
    receivers = doppler.get("receivers")
    for c in cases:
        c["result"] = ev.evaluate(c["track_csv"], c["truth_csv"])
    trajs = []
    for c in cases:
        if c["trajectory"] not in trajs:
            trajs.append(c["trajectory"])

    # Receiver geometry per trajectory, for the truth Doppler: given, else the
    # scenario of a replay's rasters, else a scenario.yml beside the truth CSV.
    receivers_by_traj = {t: receivers for t in trajs}
    spec_lines, spec_skipped = [], []
    expanded = []
    for s in spectrograms or []:
        if "raster_dir" in s and "config" in s and "path" not in s:
            expanded += spectrograms_from_replay(s["raster_dir"], s["config"], s.get("trajectory"))
            if receivers_by_traj.get(s.get("trajectory")) is None:
                receivers_by_traj[s.get("trajectory")] = [r.as_dict() for r in s["config"].receivers]
        else:
            expanded.append(s)
    for t in trajs:
        if receivers_by_traj.get(t) is None:
            truth_csv = next(c["truth_csv"] for c in cases if c["trajectory"] == t)
            yml = os.path.join(os.path.dirname(os.path.abspath(truth_csv)), "scenario.yml")
            if os.path.isfile(yml):
                try:
                    receivers_by_traj[t] = list(_scenario_receivers(yml))
                except Exception as e:  # the figures do without the truth Doppler
                    log.warning("%s: no receiver geometry for the truth Doppler: %s", yml, e)

    figures, sections = [], []
    truth_dop_by_traj = {}
    for t in trajs:
        tc = [c for c in cases if c["trajectory"] == t]
        truth = ev.read_truth(tc[0]["truth_csv"])
        tdop = dict(doppler.get("truth", {}).get(t, {}))
        if receivers_by_traj.get(t) and not tdop:
            tdop = _truth_doppler(truth, receivers_by_traj[t])
        truth_dop_by_traj[t] = tdop
        slug = _slug(t)
        sec = [f"### {_traj_name(t)} trajectory", ""]
        p = plot_trajectories(os.path.join(out_dir, f"trajectory_{slug}.png"), t, tc, truth,
                              receivers_by_traj.get(t))
        figures.append(p)
        sec.append(f"![{_traj_name(t)}: trajectories]({os.path.basename(p)})")
        p = plot_cdfs(os.path.join(out_dir, f"cdf_{slug}.png"), t, tc)
        figures.append(p)
        sec.append(f"![{_traj_name(t)}: error CDF]({os.path.basename(p)})")
        prop = next((c for c in tc if c["method"] == "paper"), None)
        base = next((c for c in tc if c["method"] == "baseline"), None)
        prop_tr = ev.read_track(prop["track_csv"]) if prop else None
        base_tr = ev.read_track(base["track_csv"]) if base else None
        p = plot_doppler(os.path.join(out_dir, f"doppler_{slug}.png"), t, prop_tr, base_tr, tdop)
        if p:
            figures.append(p)
            sec.append(f"![{_traj_name(t)}: Doppler vs time]({os.path.basename(p)})")
        sections.append("\n".join(sec))

    for s in expanded:
        missing = [k for k in ("path", "num_bins", "hop_s", "window_s") if k not in s]
        if missing:
            # Keep the rest of the report: say what was missing.
            why = (f"spectrogram entry {sorted(s)} lacks {', '.join(missing)}; "
                   "pass {receiver, path, num_bins, hop_s, window_s}")
            log.warning("write_report: %s", why)
            spec_skipped.append(why)
            continue
        rx = s.get("receiver", "")
        tr = s.get("trajectory")
        name = "spectrogram_" + _slug(rx or os.path.basename(s["path"]))
        if tr is not None:
            name += "_" + _slug(tr)
        tdop = truth_dop_by_traj.get(tr, {}).get(rx) if tr is not None else None
        p = plot_spectrogram(os.path.join(out_dir, name + ".png"), s["path"], int(s["num_bins"]),
                             float(s["hop_s"]), float(s["window_s"]), receiver=rx,
                             truth_dop=tdop,
                             dynamic_range_db=float(s.get("dynamic_range_db", 30.0)),
                             max_doppler_hz=s.get("max_doppler_hz"),
                             start_s=float(s.get("start_s", 0.0)))
        figures.append(p)
        spec_lines.append(f"![spectrogram {rx}]({os.path.basename(p)})")

    md = ["# gr-bistatic: tracking report", "",
          "90th-percentile tracking error (p90), ours beside the paper's (section V, Fig. 8).", "",
          paper_table(cases), "",
          "Targets on our simulated paper scenarios: known start p90 <= 0.3 m; start from "
          "AoA <= 0.7 m with the fusion tracker.", "",
          "## All cases", "", results_table(cases), ""]
    skipped = [c for c in cases if c["result"]["skipped"]]
    for c in skipped:
        md.append(f"- {c['label']} ({_traj_name(c['trajectory'])}): "
                  f"{c['result']['skipped']} rows outside the truth's time span, not scored.")
    if skipped:
        md.append("")
    md += ["## Figures", ""]
    if spec_lines:
        md += ["### Time-Doppler spectrograms", "",
               "CAF magnitude per hop (row = one CAF window, placed at its centre).", ""]
        md += spec_lines + [""]
    md += [f"- spectrogram skipped: {w}" for w in spec_skipped]
    md += sections
    md += ["", "## Inputs", ""]
    md += [f"- {_traj_name(c['trajectory'])} / {c['label']}: track `{c['track_csv']}`, "
           f"truth `{c['truth_csv']}`" for c in cases]
    md_path = os.path.join(out_dir, "report.md")
    with open(md_path, "w", encoding="utf-8") as f:
        f.write("\n".join(md) + "\n")
    if details:
        return {"markdown": md_path, "figures": figures, "cases": cases,
                "skipped_spectrograms": spec_skipped}
    return md_path
