#!/usr/bin/env python3
"""Charts of `caustica converge`: relative MSE against wall time, log-log.

Reads the CSV that `caustica converge` writes and draws two PNG charts in
OUT: convergence.png (the whole image) and convergence_caustic.png (the
caustic region, when the CSV has it). One curve per method through the
median of its repeats at each requested time, plotted at the median actual
seconds; error bars span the repeats' minimum to maximum. A baseline CSV
(method,seconds,relmse,caustic_relmse) adds other renderers' points. When the
CSV has the reference's own noise (reference_relmse, reference_caustic_relmse),
a dashed line marks it: errors near it are the reference's, not the method's.

It also writes OUT/convergence.md: per method the median relative MSE at
each time and the least-squares slope of log error against log time.

Usage: plot_convergence.py CONVERGENCE.csv --out DIR [--title T] [--baseline B.csv]
"""
import argparse
import csv
import math
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def series(rows, metric):
    """method -> list of (seconds median, value median, value min, value max,
    requested seconds), by requested time."""
    groups = {}
    for r in rows:
        v = number(r.get(metric))
        s = number(r.get("seconds"))
        if v is None or s is None or v <= 0:
            continue
        groups.setdefault(r["method"], {}).setdefault(float(r["requested_seconds"]), []).append((s, v))
    out = {}
    for method, by_time in groups.items():
        points = []
        for requested, runs in sorted(by_time.items()):
            secs = [s for s, _ in runs]
            vals = [v for _, v in runs]
            points.append((statistics.median(secs), statistics.median(vals), min(vals), max(vals),
                           requested))
        out[method] = points
    return out


def chart(rows, baseline, metric, baseline_metric, title, path):
    data = series(rows, metric)
    if not data:
        return False
    fig, ax = plt.subplots(figsize=(7.0, 5.0), dpi=110)
    floor = next((v for v in (number(r.get("reference_" + metric)) for r in rows) if v), None)
    if floor is not None and floor > 0:
        ax.axhline(floor, color="grey", linestyle="--", linewidth=1, label="reference's own noise")
    for method, points in data.items():
        xs = [p[0] for p in points]
        ys = [p[1] for p in points]
        lo = [p[1] - p[2] for p in points]
        hi = [p[3] - p[1] for p in points]
        ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, label=method)
    for b in baseline:
        v = number(b.get(baseline_metric))
        s = number(b.get("seconds"))
        if v is not None and s is not None and v > 0:
            ax.plot([s], [v], marker="x", markersize=9, linestyle="none", label=b["method"])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("relative MSE against the reference")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)
    return True


def slope(points):
    """Least-squares slope of log(median error) against log(median seconds)."""
    if len(points) < 2:
        return None
    xs = [math.log(p[0]) for p in points]
    ys = [math.log(p[1]) for p in points]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return None
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx


def summary(rows, title):
    """Markdown: per method the median relative MSE at each requested time
    (its median actual seconds in brackets) and the log-log slope."""
    lines = [f"# {title}: relative MSE, median over the repeats", ""]
    for metric, name in (("relmse", "whole image"), ("caustic_relmse", "caustic region")):
        data = series(rows, metric)
        if not data:
            continue
        times = sorted({float(r["requested_seconds"]) for r in rows})
        lines.append(f"## {name}")
        lines.append("")
        lines.append("| method | " + " | ".join(f"{t:g} s" for t in times) + " | slope |")
        lines.append("|---|" + "---|" * (len(times) + 1))
        floor = next((v for v in (number(r.get("reference_" + metric)) for r in rows) if v), None)
        for method, points in data.items():
            at = {p[4]: p for p in points}
            cells = [f"{at[t][1]:.4g} ({at[t][0]:.1f} s)" if t in at else "" for t in times]
            k = slope(points)
            cells.append(f"{k:.2f}" if k is not None else "")
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
        if floor:
            lines.append("")
            lines.append(f"The reference's own noise: {floor:.4g}.")
        lines.append("")
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv")
    p.add_argument("--out", required=True)
    p.add_argument("--title", default="")
    p.add_argument("--baseline")
    a = p.parse_args()
    rows = read_rows(a.csv)
    os.makedirs(a.out, exist_ok=True)
    baseline = read_rows(a.baseline) if a.baseline else []
    written = []
    whole = os.path.join(a.out, "convergence.png")
    if chart(rows, baseline, "relmse", "relmse", f"{a.title}: whole image", whole):
        written.append(whole)
    caustic = os.path.join(a.out, "convergence_caustic.png")
    if chart(rows, baseline, "caustic_relmse", "caustic_relmse", f"{a.title}: caustic region", caustic):
        written.append(caustic)
    if not written:
        print("plot_convergence: no finite relative MSE in " + a.csv, file=sys.stderr)
        return 1
    table = os.path.join(a.out, "convergence.md")
    with open(table + ".tmp", "w") as f:
        f.write(summary(rows, a.title))
    os.replace(table + ".tmp", table)
    written.append(table)
    print("plot_convergence: wrote " + ", ".join(written), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
