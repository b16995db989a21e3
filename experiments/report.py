"""The evaluation report: the paper-style Markdown tables and the plots, from committed rows.

    python experiments/report.py experiments/results/paper_table                 # -> outputs/report/paper_table/
    python experiments/report.py experiments/results/paper_table --out experiments/results/paper_table  # update the committed report

Each argument is a results folder of `joinjax eval` (its ``trials.parquet``, built from the row
files if missing or stale), or a ``trials.parquet`` / ``.csv`` file. The report goes to
``--out`` when given, else to ``outputs/report/<name of the first results folder>/``: a
committed report is only rewritten when asked for. Into that folder:

* ``report.md``: success per task x method, k/n with Wilson 95 % intervals, both as proposed
  (``success``) and after the simulated operator's adjustment (``success_adjusted``, the
  paper's protocol), with the completion, regrasps (successful rotation trials, as the paper
  counts them), grasp and base adjustment and planner times (means ± std); an overall row per
  method; where trials failed (stage counts per method, and per task for every method); the
  ablation table (each term's method against ``join``, Wilson 95 % intervals, a slot for one
  sentence per term); the teleop oracle's search cost; the time the sweep took (from the rows'
  ``finished_at`` and ``t_trial``); links to the plots. Tables use the NOMINAL trials: no
  noise, the method's own weights (no simplex point), the most common planner density;
* with rows of more than one pair of robots (the ``anchor`` / ``complement`` columns, e.g. the
  ``embodiment`` experiment; rows without them are the paper's pair, kinova_gen3 + stretch3):
  success per pair per task and method, k/n with Wilson 95 % intervals, and per pair overall
  (`pair_table`); the tables above then pool the pairs;
* ``success_by_task.png``: success rate per task and method with Wilson 95 % intervals;
* ``failures_by_stage.png``: where trials failed, stacked bars per task, one panel per method;
* ``planner_time.png``: mean planner wall-clock per phase and method (compiling trials left out);
* ``simplex_<scene>.png``: success over the Phase-2 weight simplex (when ``simplex_index``
  varies), one ternary heat map per scene and one over all;
* ``density_<column>.png``: success rate and planner time against each density setting that
  varies (grid spacing, headings, N, M);
* ``noise_<column>.png``: success rate against each noise level that varies, per method, with
  Wilson 95 % intervals.

Only numpy, pyarrow and matplotlib (Agg backend).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

NOISE_COLUMNS = ("noise_angle_deg", "noise_pixel_std", "noise_depth_std", "noise_hole_fraction")
DENSITY_COLUMNS = ("grid_spacing", "n_headings", "n_directions", "n_rolls")
TIME_COLUMNS = (("t_phase2", "t2 (s)"), ("t_phase3", "t3 (s)"), ("t_plan", "t_plan (s)"))
TASK_ORDER = ("box_lift", "open_bottle", "stir_pot", "pour", "tray_lift", "open_jar")
METHOD_ORDER = ("teleop_oracle", "join_plus", "join", "anygrasp_standin", "random_grasp", "no_sd", "no_soee", "no_sobase",
                "isotropic", "no_runway")  # fmt: skip
ROTATION_KINDS = ("unscrew", "rotate", "rotation")  # task kinds whose regrasps the table reports
STAGES = ("", "scene", "plan", "drive", "reach", "approach", "grasp", "motion", "error")
#: the ablations: (method, the term it removes or changes, the paper's claim the row tests)
ABLATIONS = (
    ("no_sd", "S_d (distance)", "the base-distance term S_d helps"),
    ("no_soee", "S_o,ee (end-effector opposition)", "end-effector opposition helps"),
    ("no_sobase", "S_o,base (base opposition)", "base opposition helps"),
    ("isotropic", "w_cmb vs Yoshikawa (task directions)", "task-directional manipulability beats isotropic"),
    ("no_runway", "sigma (runway to the joint limits)", "the runway penalty helps"),
    ("join_plus", "task rollout (added, beyond the paper)", "rolling the task motion out helps"),
)
PHASES = (("t_phase1", "Phase 1 (annotate, locate)"), ("t_phase2", "Phase 2 (base pose)"),
          ("t_close_view", "close-range view"), ("t_phase3_annotate", "Phase 3 annotate"), ("t_phase3", "Phase 3 (grasp)"))  # fmt: skip
LABELS = {
    "noise_angle_deg": "VLM direction error (degrees)", "noise_pixel_std": "VLM target-pixel error, std (pixels)",
    "noise_depth_std": "depth noise, std at 1 m (m)", "noise_hole_fraction": "depth holes (fraction of the image)",
    "grid_spacing": "Phase-2 grid spacing (m)", "n_headings": "Phase-2 headings (count)",
    "n_directions": "Phase-3 approach directions N (count)", "n_rolls": "Phase-3 rolls M (count)",
}  # fmt: skip
Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of k successes in n trials (95 % at the default z):

        centre = (p + z^2 / 2n) / (1 + z^2 / n),  half = z / (1 + z^2 / n) sqrt(p (1 - p) / n + z^2 / 4n^2)
    """
    if n <= 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z / d * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, c - h), min(1.0, c + h))


def _ci(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{100 * lo:.0f}–{100 * hi:.0f}%" if n else "--"


# ----------------------------------------------------------------------------- table access
class Rows:
    """A results table as named numpy columns (object arrays for strings, float for numbers)."""

    def __init__(self, columns: dict[str, np.ndarray]):
        self.columns = columns
        self.n = len(next(iter(columns.values()))) if columns else 0

    @staticmethod
    def load(paths) -> "Rows":
        import pyarrow as pa

        from joinjax.evaluation.results import load_table

        tables = [load_table(p) for p in paths]
        table = pa.concat_tables(tables, promote_options="permissive") if len(tables) > 1 else tables[0]
        cols = {}
        for name in table.column_names:
            values = table.column(name).to_pylist()
            if all(v is None or isinstance(v, (bool, int, float)) for v in values):
                cols[name] = np.array([np.nan if v is None else float(v) for v in values])
            else:
                cols[name] = np.array(["" if v is None else str(v) for v in values], dtype=object)
        return Rows(cols)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.columns:
            return self.columns[name]
        return np.full(self.n, np.nan)

    def has(self, name: str) -> bool:
        return name in self.columns

    def where(self, mask) -> "Rows":
        return Rows({k: v[mask] for k, v in self.columns.items()})


def _order(values, preferred) -> list:
    values = sorted(set(values), key=str)
    return [v for v in preferred if v in values] + [v for v in values if v not in preferred]


def _mean_std(x) -> str:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return "--"
    if len(x) == 1:
        return f"{x[0]:.2f}"
    return f"{x.mean():.2f} ± {x.std(ddof=1):.2f}"


def _success(rows: Rows) -> np.ndarray:
    s = rows["success"]
    return np.where(np.isfinite(s), s, 0.0) > 0.5


# ----------------------------------------------------------------------------- the nominal subset
def _nominal_mask(rows: Rows, vary: str | None = None) -> np.ndarray:
    """Trials without noise, without a simplex point, at the most common planner density; the
    column ``vary`` (a noise or density column, or "simplex_index") is left free."""
    mask = np.ones(rows.n, bool)
    for c in NOISE_COLUMNS:
        if rows.has(c) and c != vary:
            mask &= np.nan_to_num(rows[c], nan=0.0) == 0.0
    if rows.has("simplex_index") and vary != "simplex_index":
        mask &= ~np.isfinite(rows["simplex_index"])
    dens = [c for c in DENSITY_COLUMNS if c != vary]
    if mask.any():
        counts = defaultdict(int)
        for i in np.flatnonzero(mask):
            counts[tuple(rows[c][i] for c in dens)] += 1
        mode = max(counts, key=counts.get)
        for c, v in zip(dens, mode):
            if rows.has(c) and np.isfinite(v):
                mask &= rows[c] == v
    return mask


def nominal(rows: Rows) -> Rows:
    """The nominal trials (`_nominal_mask`), or all of them if there are none."""
    mask = _nominal_mask(rows)
    return rows.where(mask) if mask.any() else rows


def _adjusted(rows: Rows) -> np.ndarray | None:
    """``success_adjusted`` as bool (None when no row has it)."""
    if not rows.has("success_adjusted") or not np.isfinite(rows["success_adjusted"]).any():
        return None
    s = rows["success_adjusted"]
    return np.where(np.isfinite(s), s, 0.0) > 0.5


def markdown_table(rows: Rows) -> str:
    """The paper-style table (Table 2 of the paper, simulated): success per task x method, as
    proposed and after the simulated operator's adjustment, with Wilson 95 % intervals."""
    sub = nominal(rows)
    ok = _success(sub)
    adj = _adjusted(sub)
    head = (["Task", "Method", "Success", "95% CI", "Success adj.", "95% CI", "Completion", "Regrasps", "Adj. rot (deg)",
             "Adj. trans (cm)", "Adj. base (cm)"] + [t for _, t in TIME_COLUMNS])  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    scenes = _order(sub["scene"], TASK_ORDER)
    methods = _order(sub["method"], METHOD_ORDER)
    totals = defaultdict(lambda: [0, 0, 0, 0])
    for scene in scenes:
        for method in methods:
            m = (sub["scene"] == scene) & (sub["method"] == method)
            if not m.any():
                continue
            k, n = int(ok[m].sum()), int(m.sum())
            has_adj = adj is not None and np.isfinite(sub["success_adjusted"][m]).any()
            ka = int(adj[m].sum()) if has_adj else 0
            t = totals[method]
            t[0], t[1] = t[0] + k, t[1] + n
            if has_adj:
                t[2], t[3] = t[2] + ka, t[3] + n
            rot = sub["task_kind"][m] if sub.has("task_kind") else np.array([""] * n)
            # the paper counts regrasps on its rotation task (bottle opening), over completed trials
            rotation = np.any(np.isin(rot, ROTATION_KINDS)) or np.nansum(sub["regrasps"][m]) > 0
            regr = _mean_std(sub["regrasps"][m & ok]) if rotation else "--"
            adj_r = _mean_std(sub["adjust_rotation_deg"][m])
            adj_t = _mean_std(100.0 * sub["adjust_translation"][m])
            adj_b = _mean_std(100.0 * sub["adjust_base_distance"][m])
            warm = m & ~(np.nan_to_num(sub["compiled"], nan=0.0) > 0.5)  # compilation excluded
            times = [_mean_std(sub[c][warm]) for c, _ in TIME_COLUMNS]
            sa = (f"{ka}/{n}", _ci(ka, n)) if has_adj else ("--", "--")
            lines.append(f"| {scene} | {method} | {k}/{n} | {_ci(k, n)} | {sa[0]} | {sa[1]} | {_mean_std(sub['completion'][m])} | "
                         f"{regr} | {adj_r} | {adj_t} | {adj_b} | " + " | ".join(times) + " |")  # fmt: skip
    for method in methods:
        k, n, ka, na = totals[method]
        if n:
            sa = f"**{ka}/{na}** | {_ci(ka, na)}" if na else "-- | --"
            lines.append(f"| **overall** | {method} | **{k}/{n}** ({100.0 * k / n:.0f}%) | {_ci(k, n)} | {sa} |" + " |" * (len(head) - 6))
    return "\n".join(lines)


#: the pair of robots of a row without ``anchor`` / ``complement`` columns (the paper's)
DEFAULT_PAIR = ("kinova_gen3", "stretch3")


def robot_pairs(rows: Rows) -> np.ndarray:
    """Per row its pair of robots as "anchor + complement" (`DEFAULT_PAIR` where a row has none)."""
    def col(name, default):
        v = rows[name] if rows.has(name) else np.full(rows.n, "", dtype=object)
        return np.array([str(x) if isinstance(x, str) and x else default for x in v], dtype=object)

    return np.array([f"{a} + {c}" for a, c in zip(col("anchor", DEFAULT_PAIR[0]), col("complement", DEFAULT_PAIR[1]))], dtype=object)


def pair_table(rows: Rows) -> str:
    """Success as proposed per pair of robots x task x method (nominal trials), k/n with Wilson
    95 % intervals, then one overall row per pair and method; "" when the rows hold one pair."""
    sub = nominal(rows)
    pairs = robot_pairs(sub)
    present = _order(pairs, [f"{DEFAULT_PAIR[0]} + {DEFAULT_PAIR[1]}"])
    if len(present) < 2:
        return ""
    ok = _success(sub)
    head = ["Pair (anchor + complement)", "Task", "Method", "Success", "95% CI", "Completion", "Failed at (stage: count)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    scenes = _order(sub["scene"], TASK_ORDER)
    methods = _order(sub["method"], METHOD_ORDER)
    overall = []
    for pair in present:
        for method in methods:
            pm = (pairs == pair) & (sub["method"] == method)
            if not pm.any():
                continue
            for scene in scenes:
                m = pm & (sub["scene"] == scene)
                if not m.any():
                    continue
                k, n = int(ok[m].sum()), int(m.sum())
                stages = sorted({str(x) for x in sub["stage"][m & ~ok]})
                failed = ", ".join(f"{st or '?'}: {int(np.sum(m & ~ok & (sub['stage'] == st)))}" for st in stages) or "--"
                lines.append(f"| {pair} | {scene} | {method} | {k}/{n} | {_ci(k, n)} | {_mean_std(sub['completion'][m])} | {failed} |")
            k, n = int(ok[pm].sum()), int(pm.sum())
            overall.append(f"| **{pair}** | **overall** | {method} | **{k}/{n}** ({100.0 * k / n:.0f}%) | {_ci(k, n)} | "
                           f"{_mean_std(sub['completion'][pm])} | |")  # fmt: skip
    return "\n".join(lines + overall)


def _stage_counts(sub: Rows, mask: np.ndarray, present) -> list[int]:
    return [int(np.sum(mask & (sub["stage"] == s))) for s in present]


def failure_table(rows: Rows) -> str:
    """Where trials failed: stage counts per method (a column per stage that occurs)."""
    sub = nominal(rows)
    present = [s for s in STAGES if np.any(sub["stage"] == s)]
    methods = _order(sub["method"], METHOD_ORDER)
    head = ["Method"] + [s or "success" for s in present]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for method in methods:
        m = sub["method"] == method
        lines.append(f"| {method} | " + " | ".join(str(c) for c in _stage_counts(sub, m, present)) + " |")
    return "\n".join(lines)


def failure_tables_by_task(rows: Rows) -> str:
    """Where trials failed, for every method: stage counts per task, and the most common reasons."""
    sub = nominal(rows)
    present = [s for s in STAGES if np.any(sub["stage"] == s)]
    out = []
    for method in _order(sub["method"], METHOD_ORDER):
        mm = sub["method"] == method
        head = ["Task"] + [s or "success" for s in present]
        lines = [f"**{method}**", "", "| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
        for scene in _order(sub["scene"][mm], TASK_ORDER):
            m = mm & (sub["scene"] == scene)
            lines.append(f"| {scene} | " + " | ".join(str(c) for c in _stage_counts(sub, m, present)) + " |")
        reasons = defaultdict(int)
        for i in np.flatnonzero(mm & (sub["stage"] != "")):
            r = str(sub["reason"][i]) if sub.has("reason") else ""
            reasons[(str(sub["stage"][i]), _reason_kind(r))] += 1
        if reasons:
            top = sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))[:5]  # ties by text: the same rows, the same line
            lines += ["", "Most common: " + "; ".join(f"{st}: {why} ({c})" for (st, why), c in top) + "."]
        out.append("\n".join(lines))
    return "\n\n".join(out)


def _reason_kind(reason: str) -> str:
    """A reason without its numbers (so that 'collision a x b (3.2 mm)' groups)."""
    import re

    r = reason
    for _ in range(3):  # nested parentheses, innermost first
        r = re.sub(r"\([^()]*\)", "", r)
    r = re.sub(r"[-+]?\d+(\.\d+)?%?", "#", r)
    return " ".join(r.split())[:90]


def ablation_table(rows: Rows, claims: dict | None = None) -> str:
    """Each ablated term's method against ``join``: success k/n with Wilson 95 % intervals,
    overall and per task, the difference, and one sentence per term: ``claims[method]`` (written by
    whoever reads the data, kept beside the rows in ``claims.yaml``), else a slot for it."""
    claims = claims or {}
    sub = nominal(rows)
    if not np.any(sub["method"] == "join"):
        return ""
    present = [a for a in ABLATIONS if np.any(sub["method"] == a[0])]
    if not present:
        return ""
    ok = _success(sub)
    scenes = _order(sub["scene"], TASK_ORDER)
    head = (["Term", "Method", "Success", "95% CI", "join, same trials", "Δ vs join (pp)"] + scenes
            + ["Supports the paper's claim? (one sentence)"])  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    j = sub["method"] == "join"
    kj, nj = int(ok[j].sum()), int(j.sum())
    join_ok = {(sub["scene"][i], float(sub["seed"][i])): bool(ok[i]) for i in np.flatnonzero(j)}

    def cells(m):
        return [f"{int(ok[m & (sub['scene'] == sc)].sum())}/{int((m & (sub['scene'] == sc)).sum())}" for sc in scenes]

    lines.append(f"| (all terms) | join | {kj}/{nj} | {_ci(kj, nj)} | {kj}/{nj} | 0 | " + " | ".join(cells(j)) + " | reference |")
    for method, term, claim in present:
        m = sub["method"] == method
        k, n = int(ok[m].sum()), int(m.sum())
        # join on the same (task, seed) trials: the paired comparison
        paired = [join_ok[key] for key in ((sub["scene"][i], float(sub["seed"][i])) for i in np.flatnonzero(m)) if key in join_ok]
        kp, npair = int(sum(paired)), len(paired)
        delta = 100.0 * (k / n - kp / npair) if n and npair else float("nan")
        lines.append(f"| {term} | {method} | {k}/{n} | {_ci(k, n)} | {kp}/{npair} | {delta:+.0f} | " + " | ".join(cells(m))
                     + " | " + (" ".join(str(claims[method]).split()) if method in claims else
                                f"_(to write from the final data: does it support that {claim}?)_") + " |")  # fmt: skip
    return "\n".join(lines)


def oracle_table(rows: Rows) -> str:
    """The teleop oracle's search cost: executions and base poses per trial."""
    sub = nominal(rows)
    m = sub["method"] == "teleop_oracle"
    if not m.any() or not sub.has("oracle_executions"):
        return ""
    ok = _success(sub)
    lines = ["| Task | Success | Executions per trial | Base poses tried |", "|---|---|---|---|"]
    for scene in _order(sub["scene"][m], TASK_ORDER):
        mm = m & (sub["scene"] == scene)
        lines.append(f"| {scene} | {int(ok[mm].sum())}/{int(mm.sum())} | {_mean_std(sub['oracle_executions'][mm])} | "
                     f"{_mean_std(sub['oracle_bases_tried'][mm])} |")  # fmt: skip
    return "\n".join(lines)


def sweep_time(rows: Rows) -> str:
    """The sweep's wall clock (first trial's start to the last row, from ``finished_at`` and
    ``t_trial``) and the summed trial time."""
    import datetime as dt

    if not rows.has("finished_at"):
        return "unknown (the rows carry no finish time)"
    ends, starts = [], []
    for i in range(rows.n):
        try:
            t = dt.datetime.fromisoformat(str(rows["finished_at"][i]))
        except ValueError:
            continue
        ends.append(t)
        d = rows["t_trial"][i]
        starts.append(t - dt.timedelta(seconds=float(d) if np.isfinite(d) else 0.0))
    if not ends:
        return "unknown (no parsable finish time)"
    wall = (max(ends) - min(starts)).total_seconds()
    total = float(np.nansum(rows["t_trial"]))
    return (f"{wall / 60:.1f} min wall clock ({min(starts).isoformat()} to {max(ends).isoformat()}), "
            f"{total / 60:.1f} min of trials summed over workers ({rows.n} trials)")  # fmt: skip


# ----------------------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_simplex(rows: Rows, out: Path) -> list[Path]:
    """Ternary heat maps of the success rate over (w_d, w_oee, w_obase)."""
    if not rows.has("simplex_index") or len(set(rows["simplex_index"][np.isfinite(rows["simplex_index"])])) < 3:
        return []
    import matplotlib.tri as mtri

    plt = _plt()
    sub = rows.where(np.isfinite(rows["simplex_index"]) & _nominal_mask(rows, "simplex_index"))
    ok = _success(sub)
    written = []
    for scene in _order(sub["scene"], TASK_ORDER) + ["all"]:
        m = np.ones(sub.n, bool) if scene == "all" else sub["scene"] == scene
        pts = defaultdict(list)
        for i in np.flatnonzero(m):
            pts[(round(sub["w_d"][i], 6), round(sub["w_oee"][i], 6), round(sub["w_obase"][i], 6))].append(ok[i])
        if len(pts) < 3:
            continue
        w = np.array(list(pts))
        rate = np.array([np.mean(v) for v in pts.values()])
        x = w[:, 1] + 0.5 * w[:, 2]
        y = (math.sqrt(3) / 2) * w[:, 2]
        fig, ax = plt.subplots(figsize=(5.2, 4.6))
        tri = mtri.Triangulation(x, y)
        pc = ax.tripcolor(tri, rate, shading="gouraud", cmap="viridis", vmin=0.0, vmax=1.0)
        ax.scatter(x, y, c=rate, cmap="viridis", vmin=0, vmax=1, s=10, edgecolors="k", linewidths=0.2)
        paper = np.array([0.30, 0.35, 0.35])
        ax.plot(paper[1] + 0.5 * paper[2], math.sqrt(3) / 2 * paper[2], "r*", ms=12, label="paper (0.30, 0.35, 0.35)")
        ax.plot([0, 1, 0.5, 0], [0, 0, math.sqrt(3) / 2, 0], "k-", lw=0.8)
        ax.text(0.0, -0.06, "w_d = 1", ha="center")
        ax.text(1.0, -0.06, "w_oee = 1", ha="center")
        ax.text(0.5, math.sqrt(3) / 2 + 0.03, "w_obase = 1", ha="center")
        ax.set_xlim(-0.12, 1.12)
        ax.set_ylim(-0.16, 0.98)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, -0.04), fontsize=7, frameon=False)
        fig.colorbar(pc, ax=ax, label="success rate (fraction of trials)", shrink=0.8)
        ax.set_title(f"success over the Phase-2 weight simplex: {scene} (n = {int(m.sum())})", fontsize=9)
        path = out / f"simplex_{scene}.png"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written


def plot_density(rows: Rows, out: Path) -> list[Path]:
    plt = _plt()
    written = []
    all_rows = rows
    for col in DENSITY_COLUMNS:
        if not all_rows.has(col):
            continue
        rows = all_rows.where(_nominal_mask(all_rows, col))
        ok = _success(rows)
        values = sorted(set(rows[col][np.isfinite(rows[col])]))
        if len(values) < 2:
            continue
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6))
        for method in _order(rows["method"], METHOD_ORDER):
            mm = rows["method"] == method
            rate = [ok[mm & (rows[col] == v)].mean() if np.any(mm & (rows[col] == v)) else np.nan for v in values]
            a1.plot(values, rate, "o-", label=method)
            for tcol, style in (("t_phase2", "o-"), ("t_phase3", "s--")):
                t = [np.nanmean(rows[tcol][mm & (rows[col] == v)]) if np.any(mm & (rows[col] == v)) else np.nan for v in values]
                a2.plot(values, t, style, label=f"{method} {tcol[2:]}")
        a1.set_xlabel(LABELS.get(col, col))
        a1.set_ylabel("success rate (fraction of trials)")
        a1.set_ylim(-0.02, 1.02)
        a2.set_xlabel(LABELS.get(col, col))
        a2.set_ylabel("planner wall-clock time (s)")
        a2.set_yscale("log")
        a1.legend(fontsize=7)
        a2.legend(fontsize=7)
        fig.suptitle(f"density: {LABELS.get(col, col)}", fontsize=10)
        path = out / f"density_{col}.png"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written


def plot_noise(rows: Rows, out: Path) -> list[Path]:
    plt = _plt()
    written = []
    all_rows = rows
    for col in NOISE_COLUMNS:
        if not all_rows.has(col):
            continue
        # the other noise sources at 0, no simplex point, the common density: one axis a plot
        rows = all_rows.where(_nominal_mask(all_rows, col))
        ok = _success(rows)
        levels = rows[col]
        values = sorted(set(levels[np.isfinite(levels)]))
        if len(values) < 2:
            continue
        others = np.ones(rows.n, bool)
        fig, ax = plt.subplots(figsize=(5.2, 3.6))
        for method in _order(rows["method"], METHOD_ORDER):
            mm = (rows["method"] == method) & others
            rate, lo, hi = [], [], []
            for v in values:
                s = ok[mm & (levels == v)]
                k, n = int(s.sum()), len(s)
                p = k / n if n else np.nan
                a, b = wilson(k, n)
                rate.append(p)
                lo.append(max(0.0, p - a) if n else np.nan)
                hi.append(max(0.0, b - p) if n else np.nan)
            ax.errorbar(values, rate, yerr=[lo, hi], fmt="o-", capsize=3, label=method)
        ax.set_xlabel(LABELS.get(col, col))
        ax.set_ylabel("success rate (fraction, Wilson 95 %)")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7)
        ax.set_title(f"robustness: {LABELS.get(col, col)}", fontsize=10)
        path = out / f"noise_{col}.png"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written


def plot_success(rows: Rows, out: Path) -> list[Path]:
    """Success rate per task and method (nominal trials), Wilson 95 % error bars; a second panel
    after the simulated operator's adjustment when the rows have it."""
    sub = nominal(rows)
    if sub.n == 0:
        return []
    plt = _plt()
    scenes = _order(sub["scene"], TASK_ORDER)
    methods = _order(sub["method"], METHOD_ORDER)
    panels = [("as proposed", _success(sub))]
    adj = _adjusted(sub)
    if adj is not None:
        panels.append(("after the simulated operator's grasp / base adjustment (paper protocol)", adj))
    fig, axes = plt.subplots(len(panels), 1, figsize=(min(14.0, max(7.0, 0.22 * len(scenes) * len(methods) + 3)), 3.4 * len(panels)),
                             squeeze=False)  # fmt: skip
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(scenes))
    for ax, (title, ok) in zip(axes[:, 0], panels):
        for j, method in enumerate(methods):
            rate, lo, hi = [], [], []
            for scene in scenes:
                m = (sub["scene"] == scene) & (sub["method"] == method)
                k, n = int(ok[m].sum()), int(m.sum())
                a, b = wilson(k, n)
                p = k / n if n else np.nan
                rate.append(p)
                lo.append(max(0.0, p - a) if n else 0.0)
                hi.append(max(0.0, b - p) if n else 0.0)
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, rate, width, yerr=[lo, hi], capsize=2, label=method)
        ax.set_xticks(x, scenes, rotation=20)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("task (scene)")
        ax.set_ylabel("success rate (fraction of trials)")
        ax.set_title(f"success per task, {title}; bars: Wilson 95 % intervals", fontsize=9)
        ax.legend(fontsize=7, ncol=min(4, len(methods)), loc="upper left", bbox_to_anchor=(1.0, 1.0))
    path = out / "success_by_task.png"
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [path]


def plot_failures(rows: Rows, out: Path) -> list[Path]:
    """Where trials failed: one panel per method, stacked stage counts per task."""
    sub = nominal(rows)
    methods = _order(sub["method"], METHOD_ORDER)
    if not methods:
        return []
    plt = _plt()
    present = [s for s in STAGES if np.any(sub["stage"] == s)]
    scenes = _order(sub["scene"], TASK_ORDER)
    cols = min(3, len(methods))
    nrow = int(math.ceil(len(methods) / cols))
    fig, axes = plt.subplots(nrow, cols, figsize=(4.2 * cols, 3.2 * nrow), squeeze=False, sharey=True)
    colors = dict(zip(STAGES, ["#4daf4a", "#999999", "#984ea3", "#e41a1c", "#ff7f00", "#a65628", "#377eb8", "#f781bf", "#000000"]))
    for ax, method in zip(axes.ravel(), methods):
        mm = sub["method"] == method
        bottom = np.zeros(len(scenes))
        for stage in present:
            c = np.array([np.sum(mm & (sub["scene"] == sc) & (sub["stage"] == stage)) for sc in scenes], float)
            ax.bar(np.arange(len(scenes)), c, bottom=bottom, color=colors[stage], label=stage or "success")
            bottom += c
        ax.set_xticks(np.arange(len(scenes)), scenes, rotation=35, fontsize=7)
        ax.set_title(method, fontsize=9)
        ax.set_xlabel("task (scene)", fontsize=8)
        ax.set_ylabel("trials (count) by where they ended", fontsize=8)
    for ax in axes.ravel()[len(methods):]:
        ax.axis("off")
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(present), fontsize=8, bbox_to_anchor=(0.5, 1.02))
    fig.tight_layout()
    path = out / "failures_by_stage.png"
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [path]


def plot_planner_time(rows: Rows, out: Path) -> list[Path]:
    """Mean planner wall-clock per phase and method, stacked (trials that compiled left out)."""
    sub = nominal(rows)
    phases = [(c, label) for c, label in PHASES if sub.has(c)]
    methods = _order(sub["method"], METHOD_ORDER)
    if not phases or not methods:
        return []
    plt = _plt()
    warm = ~(np.nan_to_num(sub["compiled"], nan=0.0) > 0.5)
    fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(methods) + 2), 3.8))
    bottom = np.zeros(len(methods))
    for c, label in phases:
        v = np.array([np.nanmean(sub[c][warm & (sub["method"] == m)]) if np.any(warm & (sub["method"] == m)) else 0.0 for m in methods])
        v = np.nan_to_num(v)
        ax.bar(np.arange(len(methods)), v, bottom=bottom, label=label)
        bottom += v
    ax.set_xticks(np.arange(len(methods)), methods, rotation=30, fontsize=8)
    ax.set_xlabel("method")
    ax.set_ylabel("planner wall-clock time per trial (s)")
    ax.set_title("planner time per phase (mean over warm trials)", fontsize=9)
    ax.legend(fontsize=7)
    path = out / "planner_time.png"
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [path]


def default_out(paths) -> Path:
    """Where the report goes without ``--out``: outputs/report/<first results folder's name>/
    (never the results folder itself: a committed report is only rewritten on request)."""
    first = Path(paths[0])
    name = first.name if first.is_dir() else first.parent.name
    return REPO / "outputs" / "report" / (name or "report")


def load_claims(paths) -> dict:
    """The per-term sentences: ``claims.yaml`` ({method: sentence}) of the first results folder."""
    import yaml

    for p in paths:
        f = Path(p) / "claims.yaml" if Path(p).is_dir() else Path(p).parent / "claims.yaml"
        if f.is_file():
            data = yaml.safe_load(f.read_text(encoding="utf-8")) or {}
            if not isinstance(data, dict):
                raise SystemExit(f"report.py: {f} must map method names to sentences")
            return {str(k): str(v) for k, v in data.items()}
    return {}


def report(paths, out: Path, command: str | None = None) -> Path:
    """Write report.md and the plots for the results at ``paths`` into ``out``; returns report.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = Rows.load(paths)
    main_plots = plot_success(rows, out) + plot_failures(rows, out) + plot_planner_time(rows, out)
    plots = main_plots + plot_simplex(rows, out) + plot_density(rows, out) + plot_noise(rows, out)
    revs = sorted(set(rows["git_rev"])) if rows.has("git_rev") else []
    dirty = bool(np.any(np.nan_to_num(rows["git_dirty"], nan=0.0) > 0.5)) if rows.has("git_dirty") else False
    text = [
        "# joinjax simulated evaluation",
        "",
        f"{rows.n} trials from {', '.join(str(p) for p in paths)}; git revision(s): {', '.join(r[:12] for r in revs) or 'unknown'}"
        + (" (some rows from a DIRTY tree)" if dirty else "") + ".",
        "",
        f"Sweep time: {sweep_time(rows)}.",
    ]
    if command:
        text += ["", "Made with:", "", "```", command, "```"]
    text += [
        "",
        "## Success per task and method (nominal trials)",
        "",
        "Success k/n as proposed, then after the simulated operator's adjustment (the paper's protocol: the "
        "operator may correct the grasp, or move the base after a failed drive, before the task motion), each "
        "with its Wilson 95 % interval; the others mean ± std over the trials (regrasps: successful rotation "
        "trials, as the paper counts them; grasp / base adjustment: trials where some candidate succeeds; "
        "times: planner wall clock per phase, trials that compiled the planner left out).",
        "",
        markdown_table(rows),
        "",
        "![success per task](success_by_task.png)" if main_plots else "",
        "",
        "## Where trials failed (nominal trials)",
        "",
        failure_table(rows),
        "",
        failure_tables_by_task(rows),
        "",
        "![where trials failed](failures_by_stage.png)" if main_plots else "",
        "",
    ]
    pairs = pair_table(rows)
    if pairs:
        text += ["## Success per pair of robots (nominal trials)", "",
                 "The same trials by pair of robots (anchor + complement): success as proposed, Wilson 95 % intervals, "
                 "the completion (mean ± std) and where the failed trials stopped. The tables above pool the pairs.",
                 "", pairs, ""]  # fmt: skip
    abl = ablation_table(rows, load_claims(paths))
    if abl:
        text += ["## Ablations (nominal trials, every task)", "",
                 "Success as proposed, Wilson 95 % intervals; Δ in percentage points against join on the same (task, seed) "
                 "trials. One sentence per "
                 "term says whether the data supports the paper's claim for it.", "", abl, ""]  # fmt: skip
    orc = oracle_table(rows)
    if orc:
        text += ["## The teleop oracle's search", "",
                 "The ceiling: base poses (best feasible by S) and grasps (best by w_task) executed until one "
                 "succeeds; what that cost per trial.", "", orc, ""]  # fmt: skip
    if any(p.name == "planner_time.png" for p in plots):
        text += ["## Planner time", "", "![planner time per phase](planner_time.png)", ""]
    rest = [p for p in plots if p not in main_plots]
    if rest:
        text += ["## Sweeps", ""] + [f"![{p.stem}]({p.name})" for p in rest] + [""]
    text += ["## Plots", ""] + [f"* [{p.name}]({p.name})" for p in plots] + [""]
    path = out / "report.md"
    path.write_text("\n".join(text))
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="+", help="results folders or trials.parquet / .csv files")
    ap.add_argument("--out", default=None,
                    help="output folder; default outputs/report/<name>/ (give the results folder to update a committed report)")
    ap.add_argument("--command", default=None, help="the command that made the results (quoted in the report)")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else default_out(args.results)
    path = report([Path(p) for p in args.results], out, args.command)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
