#!/usr/bin/python3
"""Plot the motion strength curve and the temporal clusters of an animation.

Needs Debian's python3-matplotlib (hence /usr/bin/python3, not a virtualenv's python).

Input is the output of `mocast analyze --json` (file or "-" for stdin) or the CSV written by
`mocast analyze --curve` (columns frame,strength[,cluster]). Several inputs are drawn on the
same axes (e.g. two animations to compare, as in the paper's Fig. 11).

    mocast analyze seq/ --json > seq.json
    scripts/plot_motion.py seq.json -o seq.png
    scripts/plot_motion.py a.csv b.csv --normalize -o ab.png
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    """Returns (label, frames, strength, clusters or None)."""
    text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    label = "stdin" if path == "-" else os.path.basename(path.rstrip("/"))
    stripped = text.lstrip()
    if stripped.startswith("{"):
        data = json.loads(text)
        curve = data["curve"]
        clusters = data.get("cluster_of_frame")
        label = data.get("name") or label
        return label, list(range(len(curve))), curve, clusters
    rows = list(csv.DictReader(text.splitlines()))
    if not rows or "strength" not in rows[0]:
        raise ValueError(f"{path}: expected analyze --json output or a frame,strength CSV")
    frames = [int(r["frame"]) for r in rows]
    strength = [float(r["strength"]) for r in rows]
    clusters = [int(r["cluster"]) for r in rows] if "cluster" in rows[0] else None
    return label, frames, strength, clusters


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="analyze --json output or --curve CSV ('-' = stdin)")
    ap.add_argument("-o", "--output", default="motion.png", help="PNG to write (default motion.png)")
    ap.add_argument("--normalize", action="store_true", help="divide each curve by its mean")
    ap.add_argument("--title", default=None)
    args = ap.parse_args()

    series = []
    for path in args.inputs:
        try:
            series.append(load(path))
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as e:
            print(f"plot_motion: {e}", file=sys.stderr)
            return 2
    with_clusters = [s for s in series if s[3] is not None]
    nrows = 1 + len(with_clusters)
    fig, axes = plt.subplots(nrows, 1, figsize=(10, 3.2 + 1.6 * (nrows - 1)), sharex=True,
                             gridspec_kw={"height_ratios": [3] + [1] * (nrows - 1)}, squeeze=False)
    ax = axes[0][0]
    for label, frames, strength, _ in series:
        if args.normalize:
            mean = sum(strength) / len(strength) if strength else 0
            strength = [v / mean for v in strength] if mean else strength
        ax.plot(frames, strength, label=label, linewidth=1.2)
    ax.set_ylabel("motion strength" + (" / mean" if args.normalize else " (mean |R|)"))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(args.title or "Motion strength per frame")
    for row, (label, frames, _, clusters) in enumerate(with_clusters, start=1):
        cax = axes[row][0]
        cax.scatter(frames, clusters, c=clusters, cmap="tab10", s=10, marker="s", vmin=0, vmax=9)
        cax.set_ylabel(f"cluster\n{label}", fontsize="small")
        k = max(clusters) + 1 if clusters else 1
        cax.set_yticks(range(k))
        cax.set_ylim(-0.5, k - 0.5)
        cax.grid(alpha=0.3, axis="x")
    axes[-1][0].set_xlabel("frame")
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
