#!/usr/bin/env python3
"""The project's one plotting path (matplotlib): the evaluation report's figures, the loss curves and the benchmarks,
each drawn from a CSV that the C++ tools write.

  plot_csv.py panels PLOT.csv OUT.png
      PLOT.csv in long form: panel,title,x_label,y_label,y_min,y_max,series,x,y (util/plot.h writes it); panels side
      by side, one shared legend.
  plot_csv.py log LOG.csv OUT.png --columns a b c [--x step] [--window 50] [--title T]
      columns of a training log (training/), each as a moving average over --window rows.
"""
import argparse
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def fail(message):
    sys.exit(f"error: {message}")


def read_rows(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")


def add_legend(fig, axes):
    handles, labels = axes[0].get_legend_handles_labels()
    columns = max(1, min(len(labels), 2 * len(axes)))
    rows = math.ceil(len(labels) / columns)
    fig.legend(handles, labels, loc="lower center", ncol=columns, frameon=False)
    # About 0.27 inch a legend row below the axes.
    fig.tight_layout(rect=(0, min(0.45, (0.27 * rows + 0.05) / fig.get_figheight()), 1, 1))


def panels(args):
    rows = read_rows(args.csv)
    if not rows:
        fail(f"{args.csv}: no rows")
    order, data = [], {}
    for row in rows:
        try:
            key, x, y = int(row["panel"]), float(row["x"]), float(row["y"])
        except (KeyError, TypeError, ValueError):
            fail(f"{args.csv}: not a panels CSV (panel,title,x_label,y_label,y_min,y_max,series,x,y)")
        if key not in data:
            data[key] = (row, {})
            order.append(key)
        xs, ys = data[key][1].setdefault(row["series"], ([], []))
        if math.isfinite(x) and math.isfinite(y):
            xs.append(x)
            ys.append(y)
    fig, axes = plt.subplots(1, len(order), figsize=(5.25 * len(order), 4.5), squeeze=False)
    axes = list(axes[0])
    for ax, key in zip(axes, order):
        meta, series = data[key]
        for label, (xs, ys) in series.items():
            ax.plot(xs, ys, marker="o", markersize=3, linewidth=1.5, label=label)
        ax.set_title(meta["title"], fontsize=10)
        ax.set_xlabel(meta["x_label"])
        ax.set_ylabel(meta["y_label"])
        ax.set_ylim(float(meta["y_min"]), float(meta["y_max"]))
        ax.grid(alpha=0.3)
    add_legend(fig, axes)
    fig.savefig(args.output, dpi=100)


def log(args):
    rows = read_rows(args.csv)
    if not rows:
        fail(f"{args.csv}: no rows")
    for column in args.columns + ([args.x] if args.x else []):
        if column not in rows[0]:
            fail(f"{args.csv}: no column '{column}' (has {', '.join(rows[0])})")
    xs = [float(r[args.x]) for r in rows] if args.x else list(range(len(rows)))
    fig, ax = plt.subplots(figsize=(9, 5))
    for column in args.columns:
        values = [float(r[column]) for r in rows]
        smooth, total = [], 0.0
        for i, v in enumerate(values):
            total += v - (values[i - args.window] if i >= args.window else 0.0)
            smooth.append(total / min(i + 1, args.window))
        ax.plot(xs, smooth, linewidth=1.5, label=column)
    ax.set_title(args.title or args.csv, fontsize=10)
    ax.set_xlabel(args.x or "row")
    ax.set_ylabel(f"moving average over {args.window} rows")
    ax.grid(alpha=0.3)
    add_legend(fig, [ax])
    fig.savefig(args.output, dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    modes = parser.add_subparsers(dest="mode", required=True)
    p = modes.add_parser("panels", help="the report's figures")
    p.add_argument("csv")
    p.add_argument("output")
    p.set_defaults(run=panels)
    p = modes.add_parser("log", help="a training log's columns")
    p.add_argument("csv")
    p.add_argument("output")
    p.add_argument("--columns", nargs="+", required=True)
    p.add_argument("--x", default="step")
    p.add_argument("--window", type=int, default=50)
    p.add_argument("--title", default="")
    p.set_defaults(run=log)
    args = parser.parse_args()
    if getattr(args, "window", 1) < 1:
        fail("--window must be >= 1")
    args.run(args)


if __name__ == "__main__":
    main()
