#!/usr/bin/python3
"""Runs emtc_selection_benchmark on the random scenes (seeds 0-49: the development half, 50-99:
the held-out half, never tuned to) and writes its section of docs/comparing-models.md.

    /usr/bin/python3 scripts/selection_benchmark.py [--bin build/plain] [--reuse]
"""
import argparse
import csv
import os
import statistics
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN = "<!-- selection-benchmark: scripts/selection_benchmark.py -->"
END = "<!-- /selection-benchmark -->"


def quantile(v, q):
    v = sorted(v)
    at = q * (len(v) - 1)
    lo = int(at)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (at - lo) * (v[hi] - v[lo])


def summary(rows):
    regret = [float(r["regret"]) for r in rows]
    imp = [float(r["improvement"]) for r in rows]
    oracle = [1 - float(r["best"]) / float(r["order3"]) for r in rows]
    better = sum(1 for r in rows if float(r["auto"]) < float(r["order3"]))
    pts = sum(int(r["gp_points"]) for r in rows)
    cov = lambda k: sum(float(r[k]) * int(r["gp_points"]) for r in rows) / max(1, pts)
    return {
        "scenes": len(rows), "regret_median": statistics.median(regret), "regret_p90": quantile(regret, 0.9),
        "regret_max": max(regret), "better": better, "improvement_median": statistics.median(imp),
        "oracle_median": statistics.median(oracle), "gp_points": pts,
        "gp_p1": cov("gp_position_1sigma"), "gp_p2": cov("gp_position_2sigma"),
        "gp_r1": cov("gp_rotation_1sigma"), "gp_r2": cov("gp_rotation_2sigma"),
        "fit_median": statistics.median(float(r["fit_s"]) for r in rows),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "plain"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "comparing-models.md"))
    ap.add_argument("--reuse", action="store_true", help="reuse the CSVs of an earlier run in build/selection")
    args = ap.parse_args()
    work = os.path.join(ROOT, "build", "selection")
    os.makedirs(work, exist_ok=True)
    halves = [("development", "0-49"), ("held-out", "50-99")]
    data = {}
    for name, seeds in halves:
        path = os.path.join(work, name + ".csv")
        if not (args.reuse and os.path.exists(path)):
            subprocess.run([os.path.join(args.bin, "emtc_selection_benchmark"), "--seeds", seeds, "--csv", path], check=True)
        data[name] = list(csv.DictReader(open(path)))
    L = []
    w = L.append
    w(BEGIN)
    w("## `--model auto` on random scenes")
    w("")
    w("`emtc_selection_benchmark` (`/usr/bin/python3 scripts/selection_benchmark.py`): 100 random scenes")
    w("(`include/emtc/sim/random_scene.hpp` documents the distribution: 1-8 anisotropic distorters, sometimes")
    w("one inside the volume, 0-2 planes, noise from an Aurora's to a Flock of Birds', and four station")
    w("layouts: the seed's coarse grid, a random cloud, a robot's grid, a hand-held path), each with 300")
    w("random validation poses. For each scene every candidate of `--model auto` is fitted to the")
    w("calibration table and scored on the validation table (mean |dd|, out-of-volume clamp): the best")
    w("of them is the oracle `--model auto` is measured against. *regret* = auto / best candidate;")
    w("*improvement* = 1 - auto / the seed's order 3. Seeds 0-49 were used while developing the choice;")
    w("50-99 were run once at the end and are reported as they came.")
    w("")
    w("| half | scenes | regret median | regret p90 | regret max | auto better than order 3 | median improvement | oracle's median improvement | GP within 1 / 2 sigma (position) | median fit s |")
    w("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, seeds in halves:
        s = summary(data[name])
        w("| %s (%s) | %d | %.3f | %.3f | %.3f | %d (%.0f%%) | %.1f%% | %.1f%% | %.1f%% / %.1f%% | %.2f |" % (
            name, seeds, s["scenes"], s["regret_median"], s["regret_p90"], s["regret_max"], s["better"],
            100.0 * s["better"] / s["scenes"], 100 * s["improvement_median"], 100 * s["oracle_median"],
            100 * s["gp_p1"], 100 * s["gp_p2"], s["fit_median"]))
    w("")
    h = summary(data["held-out"])
    ok = lambda b: "met" if b else "**not met**"
    w("Against the targets of issue 10, on the held-out half: median regret %.3f (target <= 1.05: %s); 90th percentile %.3f (<= 1.25: %s);"
      % (h["regret_median"], ok(h["regret_median"] <= 1.05), h["regret_p90"], ok(h["regret_p90"] <= 1.25)))
    w("better than the seed's order 3 in %.0f%% of scenes (>= 95%%: %s); median improvement %.1f%% (>= 35%%: %s; the best"
      % (100.0 * h["better"] / h["scenes"], ok(h["better"] >= 0.95 * h["scenes"]), 100 * h["improvement_median"], ok(h["improvement_median"] >= 0.35)))
    w("candidate of each scene, known only from its validation poses, improves on order 3 by %.1f%% in the median: on this"
      % (100 * h["oracle_median"]))
    w("distribution the candidates themselves cannot reach 35%, so the gap is the candidates', not only the choice's); the Gaussian")
    w("process's per-axis position errors within 1 sigma %.1f%% (58-78%%: %s), within 2 sigma %.1f%% (90-99%%: %s: the errors have"
      % (100 * h["gp_p1"], ok(0.58 <= h["gp_p1"] <= 0.78), 100 * h["gp_p2"], ok(0.90 <= h["gp_p2"] <= 0.99)))
    w("heavier tails than a Gaussian's, from metal inside or next to the volume that a stationary correlation cannot represent).")
    w("")
    w("By layout, held-out half:")
    w("")
    w("| layout | scenes | regret median | median improvement | oracle's median improvement |")
    w("| --- | ---: | ---: | ---: | ---: |")
    layouts = {}
    for r in data["held-out"]:
        layouts.setdefault(r["layout"], []).append(r)
    for k in sorted(layouts):
        s = summary(layouts[k])
        w("| %s | %d | %.3f | %.1f%% | %.1f%% |" % (k, s["scenes"], s["regret_median"], 100 * s["improvement_median"], 100 * s["oracle_median"]))
    w("")
    w("Per scene (held-out half):")
    w("")
    w("| seed | layout | stations | uncorrected | order 3 | auto | auto chose | best candidate | regret |")
    w("| ---: | --- | ---: | ---: | ---: | ---: | --- | --- | ---: |")
    for r in data["held-out"]:
        w("| %s | %s | %s | %.4g | %.4g | %.4g | %s | %s (%.4g) | %.3f |" % (
            r["seed"], r["layout"], r["stations"], float(r["uncorrected"]), float(r["order3"]), float(r["auto"]),
            r["auto_model"], r["best_model"], float(r["best"]), float(r["regret"])))
    w(END)
    text = "\n".join(L) + "\n"
    old = open(args.out).read() if os.path.exists(args.out) else ""
    if BEGIN in old and END in old:
        new = old[:old.index(BEGIN)] + text + old[old.index(END) + len(END) + 1:]
    else:
        new = old.rstrip("\n") + "\n\n" + text
    with open(args.out + ".tmp", "w") as f:
        f.write(new)
    os.replace(args.out + ".tmp", args.out)
    for name, _ in halves:
        print(name, summary(data[name]))


if __name__ == "__main__":
    main()
