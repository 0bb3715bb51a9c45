#!/usr/bin/python3
"""Plots bench_groups' time per sample against the number of motion groups (log-log).
Usage: plot_groups.py data.tsv out.png"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    rows = [line.split("\t") for line in open(sys.argv[1]).read().splitlines()[1:]]
    k = [int(r[0]) for r in rows]
    culled = [float(r[1]) for r in rows]
    linear = [float(r[2]) for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
    ax.loglog(k, culled, "o-", label="spacetime culling (on from 8 groups)")
    ax.loglog(k, linear, "s--", label="every ray tries every group")
    ax.axhline(3.0 * culled[0], color="grey", lw=0.8, ls=":",
               label="target: 3x the time with one group")
    ax.set_xlabel("motion groups K (1000 asteroids in K fleets)")
    ax.set_ylabel("microseconds per sample")
    ax.set_title("Path tracing, 256 x 192, 4 samples, 2 bounces")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2])


if __name__ == "__main__":
    main()
