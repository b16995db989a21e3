"""The evaluation report: the paper-style Markdown table and the sweep plots.

    python experiments/report.py experiments/results/paper_table [more results ...] --out report/

Each argument is a results folder of `joinjax eval` (its ``trials.parquet``, built from the row
files if missing or stale), or a ``trials.parquet`` / ``.csv`` file. Writes into ``--out``:

* ``report.md``: success per task x method (k/n) with the means and standard deviations of the
  completion, regrasps, grasp adjustment and planner times, an overall row per method, and
  where trials failed (stage counts). The table uses the NOMINAL trials: no noise, the method's
  own weights (no simplex point), and the most common planner density; the sweeps get plots;
* ``simplex_<scene>.png``: success over the Phase-2 weight simplex (when ``simplex_index``
  varies), one ternary heat map per scene and one over all;
* ``density_<column>.png``: success rate and planner time against each density setting that
  varies (grid spacing, headings, N, M);
* ``noise_<column>.png``: success rate against each noise level that varies, per method, with
  binomial standard errors.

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
METHOD_ORDER = ("anygrasp_standin", "join", "no_sd", "no_soee", "no_sobase", "isotropic", "no_runway", "random_grasp")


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


def markdown_table(rows: Rows) -> str:
    """The paper-style table (Table 2 of the paper, simulated): success per task x method."""
    sub = nominal(rows)
    ok = _success(sub)
    head = ["Task", "Method", "Success", "Completion", "Regrasps", "Adj. rot (deg)", "Adj. trans (cm)"] + [t for _, t in TIME_COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    scenes = _order(sub["scene"], TASK_ORDER)
    methods = _order(sub["method"], METHOD_ORDER)
    totals = defaultdict(lambda: [0, 0])
    for scene in scenes:
        for method in methods:
            m = (sub["scene"] == scene) & (sub["method"] == method)
            if not m.any():
                continue
            k, n = int(ok[m].sum()), int(m.sum())
            totals[method][0] += k
            totals[method][1] += n
            rot = sub["task_kind"][m] if sub.has("task_kind") else np.array([""] * n)
            regr = _mean_std(sub["regrasps"][m & ok]) if np.any(rot == "unscrew") else "--"
            adj_r = _mean_std(sub["adjust_rotation_deg"][m])
            adj_t = _mean_std(100.0 * sub["adjust_translation"][m])
            warm = m & ~(np.nan_to_num(sub["compiled"], nan=0.0) > 0.5)  # compilation excluded
            times = [_mean_std(sub[c][warm]) for c, _ in TIME_COLUMNS]
            lines.append(f"| {scene} | {method} | {k}/{n} | {_mean_std(sub['completion'][m])} | {regr} | {adj_r} | {adj_t} | " + " | ".join(times) + " |")
    for method in methods:
        k, n = totals[method]
        if n:
            lines.append(f"| **overall** | {method} | **{k}/{n}** ({100.0 * k / n:.0f}%) |" + " |" * (len(head) - 3))
    return "\n".join(lines)


def failure_table(rows: Rows) -> str:
    sub = nominal(rows)
    stages = ["", "scene", "plan", "drive", "reach", "approach", "grasp", "motion"]
    present = [s for s in stages if np.any(sub["stage"] == s)]
    methods = _order(sub["method"], METHOD_ORDER)
    head = ["Method"] + [s or "success" for s in present]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for method in methods:
        m = sub["method"] == method
        lines.append(f"| {method} | " + " | ".join(str(int(np.sum(m & (sub['stage'] == s)))) for s in present) + " |")
    return "\n".join(lines)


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
        fig.colorbar(pc, ax=ax, label="success rate", shrink=0.8)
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
        a1.set_xlabel(col)
        a1.set_ylabel("success rate")
        a1.set_ylim(-0.02, 1.02)
        a2.set_xlabel(col)
        a2.set_ylabel("planner time (s)")
        a2.set_yscale("log")
        a1.legend(fontsize=7)
        a2.legend(fontsize=7)
        fig.suptitle(f"density: {col}", fontsize=10)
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
            rate, err = [], []
            for v in values:
                s = ok[mm & (levels == v)]
                p = s.mean() if len(s) else np.nan
                rate.append(p)
                err.append(math.sqrt(p * (1 - p) / len(s)) if len(s) else np.nan)
            ax.errorbar(values, rate, yerr=err, fmt="o-", capsize=3, label=method)
        ax.set_xlabel(col)
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7)
        ax.set_title(f"robustness: {col}", fontsize=10)
        path = out / f"noise_{col}.png"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written


def report(paths, out: Path, command: str | None = None) -> Path:
    """Write report.md and the plots for the results at ``paths`` into ``out``; returns report.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = Rows.load(paths)
    plots = plot_simplex(rows, out) + plot_density(rows, out) + plot_noise(rows, out)
    revs = sorted(set(rows["git_rev"])) if rows.has("git_rev") else []
    text = [
        "# joinjax simulated evaluation",
        "",
        f"{rows.n} trials from {', '.join(str(p) for p in paths)}; git revision(s): {', '.join(r[:12] for r in revs) or 'unknown'}.",
    ]
    if command:
        text += ["", "Made with:", "", "```", command, "```"]
    text += [
        "",
        "## Success per task and method (nominal trials)",
        "",
        "Success k/n; the others mean ± std over the trials (regrasps: successful rotation trials; grasp "
        "adjustment: trials where some candidate succeeds; times: planner wall clock per phase, trials that "
        "compiled the planner left out).",
        "",
        markdown_table(rows),
        "",
        "## Where trials failed (nominal trials)",
        "",
        failure_table(rows),
        "",
    ]
    if plots:
        text += ["## Plots", ""] + [f"![{p.stem}]({p.name})" for p in plots] + [""]
    path = out / "report.md"
    path.write_text("\n".join(text))
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="+", help="results folders or trials.parquet / .csv files")
    ap.add_argument("--out", default=None, help="output folder (default: the first results folder)")
    ap.add_argument("--command", default=None, help="the command that made the results (quoted in the report)")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else (Path(args.results[0]) if Path(args.results[0]).is_dir() else Path(args.results[0]).parent)
    path = report([Path(p) for p in args.results], out, args.command)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
