"""The sweep's plots: gain against K and s_min, one row of panels per delta."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np


def _gain_figure(rows: list[dict], metric: str, title: str, ks: list, smins: list, deltas: list):
    """Figure: per Δ, gain against K (a line per s_min) and against s_min (a line per K)."""
    # lazy: matplotlib loads only for pictures
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.2 * len(deltas) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(deltas), 2, squeeze=False)
    by: dict = {}
    for r in rows:
        if r.get(metric) is not None and not r.get("error"):
            by.setdefault((r["robots"], r["s_min"], r["delta"]), []).append(float(r[metric]))

    def series(xs, key):
        mean, lo, hi = [], [], []
        for x in xs:
            v = by.get(key(x))
            mean.append(np.mean(v) if v else np.nan)
            lo.append(np.min(v) if v else np.nan)
            hi.append(np.max(v) if v else np.nan)
        return np.array(mean), np.array(lo), np.array(hi)

    many = len({r["input"] for r in rows}) > 1
    for i, d in enumerate(deltas):
        ax_k, ax_s = axes[i]
        for s in smins:
            m, lo, hi = series(ks, lambda k, s=s, d=d: (k, s, d))
            (line,) = ax_k.plot(ks, m, marker="o", label=f"s_min {s:g}")
            if many:
                ax_k.fill_between(ks, lo, hi, color=line.get_color(), alpha=0.12)
        for k in ks:
            m, lo, hi = series(smins, lambda s, k=k, d=d: (k, s, d))
            (line,) = ax_s.plot(smins, m, marker="o", label=f"K = {k}")
            if many:
                ax_s.fill_between(smins, lo, hi, color=line.get_color(), alpha=0.12)
        for ax, xl in ((ax_k, "heads K"), (ax_s, "s_min (mm)")):
            ax.set_xlabel(xl)
            ax.set_ylabel(f"{metric}{' (mean, min-max)' if many else ''}")
            ax.set_title(f"Δ = {d:g} mm")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small")
        ax_k.set_xticks(ks)
    fig.suptitle(title)
    return fig


def plot_files(out: Path, rows: list[dict], metric: str, names: list[str], ks, smins, deltas) -> list[tuple]:
    """The plots as ``(path, bytes)``: ``plots/<name>.png`` an input, and ``plots/corpus.png``."""
    plots = out / "plots"
    files = []

    def save(fig, path: Path) -> None:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        files.append((path, buf.getvalue()))

    for name in names:
        mine = [r for r in rows if r["name"] == name]
        save(_gain_figure(mine, metric, f"{name}: {metric}", ks, smins, deltas), plots / f"{name}.png")
    save(
        _gain_figure(rows, metric, f"corpus of {len(names)} inputs: {metric}", ks, smins, deltas), plots / "corpus.png"
    )
    return files
