#!/usr/bin/python3
"""Draws the seed paper's figures from `emtc_eval --residuals` output, for any table.

usage: plot_residuals.py RESIDUALS.csv OUT_PREFIX [--title TEXT]

Writes OUT_PREFIX_fig1_fig5_surface.png (the validation points' reported surface before and after
correction, the seed's Figs. 1 and 5), OUT_PREFIX_fig2_x.png (measured and corrected x against
true x, Fig. 2), OUT_PREFIX_fig3_hist.png (histograms of |dd| before and after, Fig. 3) and, when
the table has orientation, OUT_PREFIX_fig4_azimuth.png (azimuth per point before and after, Fig. 4).
Needs Debian's python3-matplotlib.
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    unit = "?"
    lines = []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                if "lengths in " in line:
                    unit = line.split("lengths in ")[1].split(",")[0].strip()
                continue
            lines.append(line)
    rows = list(csv.DictReader(lines))
    cols = {k: [float(r[k]) for r in rows] for k in rows[0].keys()}
    return cols, unit


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("residuals")
    ap.add_argument("prefix")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    c, unit = read(a.residuals)
    title = (a.title + ": ") if a.title else ""
    written = []

    # Figs. 1 and 5: the surface the validation points span, as reported and as corrected.
    fig = plt.figure(figsize=(11, 4.8))
    for i, (which, label) in enumerate((("meas", "measured (Fig. 1)"), ("corr", "corrected (Fig. 5)"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.plot_trisurf(c[which + "_x"], c[which + "_z"], c[which + "_y"], cmap="viridis", edgecolor="none", alpha=0.9)
        ax.scatter(c["true_x"], c["true_z"], c["true_y"], s=4, color="k", label="true")
        ax.set_xlabel("x (%s)" % unit)
        ax.set_ylabel("z (%s)" % unit)
        ax.set_zlabel("y (%s)" % unit)
        ax.set_title(title + label)
        lo, hi = min(c["true_y"]) - 1.5, max(c["true_y"]) + 1.5
        ax.set_zlim(lo, hi)
        ax.legend(loc="upper left")
    fig.tight_layout()
    written.append(a.prefix + "_fig1_fig5_surface.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    # Fig. 2: measured and corrected x against true x.
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    lo, hi = min(c["true_x"]), max(c["true_x"])
    for ax, which, label in ((axes[0], "meas", "measured x (Fig. 2a)"), (axes[1], "corr", "corrected x (Fig. 2b)")):
        ax.plot([lo, hi], [lo, hi], "k:", lw=1)
        ax.plot(c["true_x"], c[which + "_x"], "o", ms=3)
        ax.set_xlabel("true x (%s)" % unit)
        ax.set_title(title + label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("x (%s)" % unit)
    fig.tight_layout()
    written.append(a.prefix + "_fig2_x.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    # Fig. 3: histograms of the distance error before and after.
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    top = max(max(c["meas_error_d"]), max(c["corr_error_d"]))
    bins = [top * k / 20 for k in range(21)]
    for ax, key, label in ((axes[0], "meas_error_d", "measured (Fig. 3a)"), (axes[1], "corr_error_d", "corrected (Fig. 3b)")):
        ax.hist(c[key], bins=bins, weights=[100.0 / len(c[key])] * len(c[key]), edgecolor="k")
        ax.set_xlabel("|dd| (%s)" % unit)
        ax.set_title(title + label)
    axes[0].set_ylabel("% of points")
    fig.tight_layout()
    written.append(a.prefix + "_fig3_hist.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    # Fig. 4: azimuth per point.
    if "meas_azimuth" in c:
        fig, ax = plt.subplots(figsize=(10, 4))
        n = range(1, len(c["meas_azimuth"]) + 1)
        ax.plot(n, c["true_azimuth"], "k:", lw=1, label="true")
        ax.plot(n, c["meas_azimuth"], "o-", ms=3, lw=0.8, label="measured")
        ax.plot(n, c["corr_azimuth"], "s-", ms=3, lw=0.8, label="corrected")
        ax.set_xlabel("point")
        ax.set_ylabel("azimuth (deg)")
        ax.set_title(title + "azimuth per point (Fig. 4)")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        written.append(a.prefix + "_fig4_azimuth.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    for w in written:
        print("wrote", w)


if __name__ == "__main__":
    main()
