#!/usr/bin/python3
"""Compares every emtc model on the simulator's four scenarios; writes docs/comparing-models.md.
Rerun: /usr/bin/python3 scripts/compare_models.py   (about 5 minutes on 2 cores)

Steps per scenario: emtc_simulate SCENARIO --seed 1, then emtc_compare CAL VAL --physics
--markdown (every model fitted to the calibration table, settings chosen by 10-fold
cross-validation on it alone, errors on the validation table), and the issue's targets checked
from the same numbers. Needs the tools built in build/plain (scripts/run_tests.sh builds them
there), or pass --bin DIR.
"""
import argparse
import os
import random
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CAVE_TRANSMITTER = "0.06,8.42,-2.32"  # ft, the CAVE's room frame (include/emtc/sim/scenarios.hpp)
SCENARIOS = [
    # name, length unit, transmitter in the table's frame, placement half-width (table unit)
    ("cave", "ft", CAVE_TRANSMITTER, 0.5 / 30.48),
    ("aurora", "mm", "0,0,0", 0.25),
    ("random-orientation", "ft", CAVE_TRANSMITTER, 0.5 / 30.48),
    ("dense", "ft", CAVE_TRANSMITTER, 0.5 / 30.48),
]


def run(cmd):
    return subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout


def rows(markdown):
    """The model rows of emtc_compare --markdown: name -> list of cells."""
    out = {}
    for line in markdown.splitlines():
        if not line.startswith("| ") or line.startswith("| model") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        out[cells[0]] = cells
    return out


def tidy(table):
    """Markdown table of emtc_compare: |dd| escaped in the header, short rows padded."""
    out = []
    width = None
    for line in table.splitlines():
        if line.startswith("| model"):
            line = line.replace(" |dd| ", " \\|dd\\| ").replace(" \\\\|dd\\\\| ", " \\|dd\\| ")
            width = line.replace("\\|", "").count("|")
        elif width and line.startswith("| ") and line.rstrip().count("|") < width:
            line = line.rstrip() + " |" * (width - line.rstrip().count("|"))
        out.append(line)
    return "\n".join(out) + "\n"


def mean_placement_offset(half_width):
    """Mean length of a uniform offset in the cube +-half_width (Monte Carlo, fixed seed)."""
    rng = random.Random(1)
    n = 200000
    s = sum((rng.uniform(-1, 1) ** 2 + rng.uniform(-1, 1) ** 2 + rng.uniform(-1, 1) ** 2) ** 0.5 for _ in range(n))
    return half_width * s / n


BENCH_BEGIN = "<!-- selection-benchmark: scripts/selection_benchmark.py -->"
BENCH_END = "<!-- /selection-benchmark -->"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "plain"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "comparing-models.md"))
    ap.add_argument("--reuse", action="store_true", help="reuse emtc_compare outputs of an earlier run in build/compare")
    args = ap.parse_args()
    tool = lambda name: os.path.join(args.bin, name)
    work = os.path.join(ROOT, "build", "compare")
    os.makedirs(work, exist_ok=True)
    lines = []
    w = lines.append
    w("# Comparing the models on the simulated scenarios")
    w("")
    w("Written by `/usr/bin/python3 scripts/compare_models.py` (emtc_simulate SCENARIO --seed 1, then")
    w("`emtc_compare CAL VAL --physics --markdown`). Every model is fitted to the calibration table only;")
    w("the settings of ridge, RBF, grid and look-up, and `--model auto`'s choice among all of them (and their")
    w("stacked ensemble), come from cross-validation on that table (README \"Choosing\": spatial folds, 5-fold")
    w("x 2, trimmed score, one-standard-error rule toward the cheaper model), with each held-out station")
    w("corrected as the node would (`out_of_volume` clamp). The errors are on the validation table, corrections as fitted (no")
    w("out-of-volume policy). *CV mean |dd|* is the cross-validated error the choice was made on. Fit")
    w("times include the cross-validation; correction times are per pose, one core, in this process.")
    w("The physics model is given the transmitter's position and is not among `--model auto`'s candidates")
    w("(it is slower to fit and needs that position). Lengths in the scenario's unit, angles in degrees.")
    w("")
    summary = []
    for name, unit, transmitter, half_width in SCENARIOS:
        cal = os.path.join(work, name + "_calibration.csv")
        val = os.path.join(work, name + "_validation.csv")
        saved = os.path.join(work, name + ".md")
        if args.reuse and os.path.exists(saved):
            md = open(saved).read()
        else:
            run([tool("emtc_simulate"), name, "--seed", "1", "-o", work])
            md = run([tool("emtc_compare"), cal, val, "--length-unit", unit, "--physics", "--transmitter", transmitter, "--markdown"])
            open(saved, "w").write(md)
        table = tidy(md.split("\n", 1)[1])
        w("## `%s`" % name)
        w("")
        w(md.split("\n", 1)[0].replace("emtc_compare: ", "").replace(work + "/", ""))
        w("")
        w(table.rstrip())
        w("")
        r = rows(table)
        mean = lambda row: float(r[row][3]) if row in r and len(r[row]) > 3 and r[row][3] not in ("", "-") else float("nan")
        fixed = {o: mean("polynomial order %d" % o) for o in range(1, 8)}
        fixed = {o: v for o, v in fixed.items() if v == v}
        best_order = min(fixed, key=fixed.get)
        models = [k for k in r if k not in ("uncorrected", "physics", "--model auto") and mean(k) == mean(k)]
        best_model = min(models, key=mean)
        checks = []
        checks.append("`--order auto` %.4g vs the best fixed order (%d) %.4g: %+.1f%% (target: within 10%%)" %
                      (mean("--order auto"), best_order, fixed[best_order], 100 * (mean("--order auto") / fixed[best_order] - 1)))
        checks.append("`--model auto` %.4g (%s) vs the best model (%s) %.4g: %+.1f%% (target: within 10%%)" %
                      (mean("--model auto"), r["--model auto"][1], best_model, mean(best_model), 100 * (mean("--model auto") / mean(best_model) - 1)))
        if name == "cave":
            checks.append("`--model auto` vs the seed's order 3 (%.4g): %.1f%% lower (target: at least 25%%)" %
                          (fixed[3], 100 * (1 - mean("--model auto") / fixed[3])))
        if name == "dense":
            noise = mean_placement_offset(half_width)
            checks.append("`--model auto` %.4g vs the mean placement offset %.4g (uniform +-%.4g per axis): %.2fx (target: within 2x)" %
                          (mean("--model auto"), noise, half_width, mean("--model auto") / noise))
        checks.append("physics model %.4g: %.2fx the `--model auto` error" % (mean("physics"), mean("physics") / mean("--model auto")))
        for c in checks:
            w("- " + c)
        w("")
        summary.append((name, checks))
    # The random-scene benchmark's section (scripts/selection_benchmark.py) is kept as it was.
    kept = ""
    if os.path.exists(args.out):
        old = open(args.out).read()
        if BENCH_BEGIN in old and BENCH_END in old:
            kept = old[old.index(BENCH_BEGIN):old.index(BENCH_END) + len(BENCH_END)] + "\n"
    with open(args.out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n" + ("\n" + kept if kept else ""))
    os.replace(args.out + ".tmp", args.out)
    for name, checks in summary:
        print(name)
        for c in checks:
            print("  " + c)
    print("wrote " + args.out)


if __name__ == "__main__":
    main()
