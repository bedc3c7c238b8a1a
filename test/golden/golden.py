#!/usr/bin/python3
"""Golden outputs of the tools: emtc_simulate's tables, emtc_fit's text and calibration files,
emtc_eval's text and JSON, emtc_compare's accuracy columns, on the bundled tables and every
scenario of emtc_simulate (seed 1).

The expected files under test/golden/expected/ were generated at f85cff0 (before the layered
redesign) and regenerated for issue 10, whose model choice changes `--model auto`, `--model M`
with settings chosen, and the cross-validation tables by design (spatial folds, repeats, the
trimmed score, the one-standard-error rule, the cost limit, the Gaussian process and the ensemble
as candidates); everything else was checked unchanged against the f85cff0 files first. They
were regenerated again when the physics model became a candidate of `--model auto` (a new row in
its table), its parameters bounded and fitted on spread stations (the physics outputs), and
selection gained the robust refit without suspect stations (the outputs of `--model M` with
settings chosen where it applies): exactly the 65 files that differed changed, nothing else. And
once more when the correction's rounding changed (issue 14: the rotation-vector exponential by its
series, the normalisation by a product with the inverse half extent, the terms summed in two
chains, the quaternion normalised by a Newton step): `compare` below ran the tools of 0b81487 and
of the change side by side, and every output was the same text but for numbers, the largest
change 1.1e-8 relative (on residual minima of 1e-7, so 1e-15 absolute) and 6e-9 on an
evaluation; 86 files changed. And once more when the physics fit got faster (session 34: the
forward model's tracker solve in closed form with Newton's polar iteration, and a
forward-difference Jacobian in Levenberg-Marquardt): exactly the 16 outputs that fit the physics
model changed (its row of each `--model auto` table, the files of the models chosen beside it, and
the bundled table's physics fit), the simulated tables and every other output byte for byte the
same; the bundled CAVE physics fit evaluates the same to four digits, the Aurora ensemble with
its physics member the same or better (largest validation error 3.554 -> 3.551 mm). And once
more in session 36 (the physics search stagewise, its forward model on precomputed sources; the
grid solved densely on its penalty's cached factor; the polynomial's singular values by BDCSVD):
`compare` against the tools of 9b7ca1d, 47 outputs changed, 32 of them only within 1e-9 relative
(the grid and the singular values' rounding), the other 15 those that fit the physics model (its
rows of the `--model auto` tables and their standard errors, the Aurora ensemble's weights, 0.74
/ 0.18 / 0.086 -> 0.72 / 0.13 / 0.16 of the same members, the bundled table's physics fit); then
Levenberg-Marquardt's convergence test at SciPy's ftol (1e-8, from 1e-10) moved 14 of those
again, every model choice and the bundled physics fit's evaluation the same. And once more in
session 37 (every order of `--order auto`'s k-fold from one QR per fold, the RBF solved by the
null-space Cholesky): 38 outputs changed, the calibration files' hashes and the evaluations only
within 1e-9 relative but one (the dense table's `--model auto` ensemble, with its RBF member's
condition of 1.7e4, 1.5e-7), and the RBF's "condition number about" line, which is now the
condition of the reduced system the fit solves (1200.4 -> 103.9 on the CAVE's 92 unknowns), not
the saddle point's; every `--model auto` and `--order auto` table the same byte for byte. And
once more in session 40 (the RBF's tail factorised once, with column pivots, and Q^T G Q formed
as one block reflector): `compare` against the tools of 482e8c1's fitting code, 27 outputs
changed, every RBF calibration and evaluation within 2.3e-7 relative (the dense table's RBF, 1e-12
or less on the others) and the RBF's "condition number about" line (an estimate from the
Cholesky factor's 1-norm, which depends on the basis of the tail's null space: 103.9 -> 93.9 on
the CAVE); every `--model auto` table the same byte for byte. Then the grid's row-by-row QR in
panels of 32 columns, each applied as a block reflector: 20 outputs changed (the grid and
`--model auto` calibrations and their evaluations), every calibration within 1e-9 relative and
every evaluation within 2.3e-10; no text output changed. And once more in session 41 (the physics
fit's polishing fits stop at 1e-3 of the residual variance a step, its starts by successive
halving, its inverse by Newton-Broyden, its polar iteration stopped one step sooner): exactly the
16 outputs that fit the physics model changed (its rows of the `--model auto` tables and the
standard errors paired against the chosen model, the calibrations chosen beside it, the Aurora
ensemble's weights 0.72 / 0.13 / 0.16 -> 0.72 / 0.19 / 0.092 of the same members, the bundled
table's physics fit, whose evaluation is the same to four digits); every model choice the same. And
once more in session 42, when the linear-kernel RBF's smoothing took the sign under which the
kernel is conditionally positive definite (it was added with the cubic kernel's, which made the
system pass through singularity: `rbf r smoothing 0.1` scored 2.48 ft on the dense table against
0.021 unsmoothed, 0.022 now): exactly the 54 outputs that fit an RBF of the linear kernel with
smoothing or choose beside one changed (the `rbf` fits, `--kernel r --smoothing 0.001`, on every
table; every `--model auto` table, whose trimmed score and standard errors depend on every
candidate's errors; the learning curve's RBF; the two emtc_compare tables); the CAVE's
`--model auto` ensemble and the learning curve now take `rbf r smoothing 0` where they took
`smoothing 0.001` (0.1066 against 0.1067), every other model choice the same, every evaluation the
same to the third digit. (The AVX2 Cholesky of the same session does not show here: the tools run
with EMTC_NO_AVX2=1, which keeps Eigen's LLT, bit for bit.) And once more in session 43, when a
grid fit became two reductions (the stations' rows, then the penalty's triangle against theirs):
`compare` against the tools of 7bf6dfe, exactly the 20 outputs that fit a grid changed (the `grid`
calibrations and the `--model auto` ones, whose ensembles have a grid member, and their
evaluations' JSON), the largest relative change of a number 2.25e-10 (the dense table), every
text output the same byte for byte. (The session's AVX-512 kernels and packed products do not
show: with EMTC_NO_AVX2=1 the products are Eigen's own.) By

    /usr/bin/python3 test/golden/golden.py generate build/plain test/golden/expected

and every later build must reproduce them:

    /usr/bin/python3 test/golden/golden.py check build/plain test/golden/expected [GROUP]

A change meant to move only rounding is checked against the tools of an earlier build first:

    /usr/bin/python3 test/golden/golden.py compare OLD_TOOLS_DIR NEW_TOOLS_DIR [GROUP]

Text outputs are compared byte for byte. Calibration files are compared as YAML trees with every
scalar as its text (so numbers must match digit for digit), without `provenance` (it holds the
time of the fit), `format_version` and `error_model` (a section added later), and with the sections a later format moved put back where
format 1 had them (`as_format_1`). emtc_compare's fit-time and ns/pose columns are timings and
are blanked.
"""
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "data")

# (group, table name, length unit). The bundled CAVE tables, then each scenario of emtc_simulate.
TABLES = [
    ("bundled", "cave", "ft"),
    ("cave", "sim_cave", "ft"),
    ("aurora", "sim_aurora", "mm"),
    ("random-orientation", "sim_random-orientation", "ft"),
    ("dense", "sim_dense", "ft"),
]

# emtc_fit settings run on every table (name, arguments).
FITS = [
    ("order3", ["--order", "3"]),
    ("order-auto", ["--order", "auto"]),
    ("model-auto", []),
    ("grid", ["--model", "grid", "--grid-nodes", "5"]),
    ("lookup", ["--model", "lookup", "--weight", "bump"]),
    ("rbf", ["--model", "rbf", "--kernel", "r", "--smoothing", "0.001"]),
    ("ridge", ["--model", "ridge"]),
    ("legendre-none", ["--order", "4", "--basis", "legendre", "--rotation", "none", "--margin", "0.5"]),
]
# Only on the bundled CAVE table: the seed's Euler method, the physics model, a learning curve.
BUNDLED_FITS = [
    ("euler3", ["--order", "3", "--rotation", "euler"]),
    ("physics", ["--model", "physics", "--transmitter", "0.06,8.42,-2.32"]),
    ("learning-curve", ["--model", "rbf", "--learning-curve"]),
]
COMPARE = {"bundled", "aurora"}
# The golden files pin the exact models: emtc_fit runs with --exact, which stores the model
# without its compiled form (issue 14's tricubic lattice, on by default since). The compiled form
# is held to its tolerance of the exact model by test_model_contract and test_compile instead,
# and emtc_fit's default by Tools.FitCompilesAModelWorthCompiling. Set EMTC_GOLDEN_OLD_TOOLS=1
# for `compare` against tools older than --exact.
EXACT = [] if os.environ.get("EMTC_GOLDEN_OLD_TOOLS") else ["--exact"]


def as_format_1(tree):
    """A calibration file's tree in format 1's layout (identity for a format-1 file)."""
    tree = dict(tree)
    tree.pop("provenance", None)
    tree.pop("format_version", None)
    # Added after the golden files (issue 12): each calibration's error model from held-out
    # errors, an optional section; it is checked by test_io (round trip) and test_models (the
    # estimate against the true errors), and everything else must still match digit for digit.
    tree.pop("error_model", None)
    if "physics" in tree:  # format 2 stores the physics model's tabulated inverse
        tree["physics"] = dict(tree["physics"])
        tree["physics"].pop("inverse", None)
    return tree


def canonical_yaml(path):
    with open(path) as f:
        tree = yaml.load(f, Loader=yaml.BaseLoader)  # every scalar stays text
    return json.dumps(as_format_1(tree), sort_keys=True, indent=1)


# The tools take emtc's portable (SSE2) code: its results are the same bits on every x86-64 CPU,
# where the AVX2 + FMA kernels round differently (tests hold them to the portable code to 1e-12).
TOOL_ENV = dict(os.environ, EMTC_NO_AVX2="1")


def run(cmd, cwd):
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=TOOL_ENV)
    return "exit %d\n%s" % (p.returncode, p.stdout)


def blank_timings(text):
    """emtc_compare's rows with the 'fit s' and 'ns/pose' columns (9 + 10 characters) blanked."""
    lines = text.split("\n")
    out = []
    start = None
    for line in lines:
        if start is None and "fit s" in line and "ns/pose" in line:
            start = line.index("fit s") + len("fit s") - 9
        if start is not None and len(line) > start and not line.startswith("emtc_compare"):
            line = line[:start] + " " * min(19, len(line) - start) + line[start + 19:]
        out.append(line)
    return "\n".join(out)


def outputs(tools, group, keep_trees=False):
    """{name: text} of every output of the group, computed in a fresh directory. keep_trees: large
    calibration trees as they are, not hashed (for `compare`)."""
    fit, evaluate, simulate, compare = (os.path.join(tools, t) for t in ("emtc_fit", "emtc_eval", "emtc_simulate", "emtc_compare"))
    res = {}
    work = tempfile.mkdtemp(prefix="emtc_golden_")
    try:
        for g, name, unit in TABLES:
            if g != group:
                continue
            if g == "bundled":
                shutil.copy(os.path.join(DATA, "cave_calibration.csv"), os.path.join(work, "cal.csv"))
                shutil.copy(os.path.join(DATA, "cave_validation.csv"), os.path.join(work, "val.csv"))
            else:
                res[name + ".simulate.txt"] = run([simulate, g, "-o", ".", "--seed", "1"], work)
                for part, short in (("calibration", "cal"), ("validation", "val")):
                    os.replace(os.path.join(work, "%s_%s.csv" % (g, part)), os.path.join(work, short + ".csv"))
                    with open(os.path.join(work, short + ".csv"), "rb") as f:
                        res["%s.%s.sha256" % (name, short)] = hashlib.sha256(f.read()).hexdigest() + "\n"
            fits = FITS + (BUNDLED_FITS if g == "bundled" else [])
            for fname, args in fits:
                key = "%s.%s" % (name, fname)
                res[key + ".fit.txt"] = run([fit, "cal.csv", "-o", "c.yaml", "--length-unit", unit] + EXACT + args, work)
                if not os.path.exists(os.path.join(work, "c.yaml")):
                    continue
                tree = canonical_yaml(os.path.join(work, "c.yaml"))
                # Large calibrations (RBF centres, grids) are kept as the hash of their tree.
                if len(tree) > 16000 and not keep_trees:
                    res[key + ".calibration.sha256"] = hashlib.sha256(tree.encode()).hexdigest() + "\n"
                else:
                    res[key + ".calibration.json"] = tree
                res[key + ".eval.txt"] = run([evaluate, "c.yaml", "val.csv"], work)
                res[key + ".eval.json"] = run([evaluate, "c.yaml", "val.csv", "--json"], work)
                res[key + ".eval-extrapolate.txt"] = run([evaluate, "c.yaml", "val.csv", "--out-of-volume", "extrapolate"], work)
                os.remove(os.path.join(work, "c.yaml"))
            if g in COMPARE:
                res[name + ".compare.txt"] = blank_timings(run([compare, "cal.csv", "val.csv", "--length-unit", unit], work))
    finally:
        shutil.rmtree(work)
    return res


def groups():
    return [g for g, _, _ in TABLES]


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)")


def compare_texts(a, b, rel):
    """(ok, largest relative difference): the texts equal but for numbers within rel of each other."""
    pa, pb = NUMBER.split(a), NUMBER.split(b)
    na, nb = NUMBER.findall(a), NUMBER.findall(b)
    if pa != pb or len(na) != len(nb):
        return False, float("inf")
    worst = 0.0
    for x, y in zip(na, nb):
        if x == y:
            continue
        fx, fy = float(x), float(y)
        d = abs(fx - fy) / max(abs(fx), abs(fy), 1e-300)
        worst = max(worst, d)
    return worst <= rel, worst


def compare(old_tools, new_tools, todo, rel=1e-9):
    """Every output of two builds: equal but for numbers within rel (relative) of each other. For
    a change that moves only rounding (the golden files are regenerated after it passes)."""
    failed = 0
    for group in todo:
        a, b = outputs(old_tools, group, True), outputs(new_tools, group, True)
        if sorted(a) != sorted(b):
            print("compare %s: outputs differ in name" % group)
            failed += 1
        changed, worst = 0, 0.0
        for name in sorted(set(a) & set(b)):
            if a[name] == b[name]:
                continue
            changed += 1
            ok, d = compare_texts(a[name], b[name], rel)
            worst = max(worst, d)
            if not ok:
                failed += 1
                print("compare %s: %s differs beyond %g relative (largest %g)" % (group, name, rel, d))
        print("compare %s: %d outputs, %d changed, largest relative change of a number %.3g" % (group, len(a), changed, worst))
    return 1 if failed else 0


def main():
    if len(sys.argv) >= 4 and sys.argv[1] == "compare":
        return compare(os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3]), sys.argv[4:] or groups())
    if len(sys.argv) < 4 or sys.argv[1] not in ("generate", "check"):
        print(__doc__)
        return 2
    mode, tools, expected = sys.argv[1], os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    todo = sys.argv[4:] or groups()
    failed = 0
    for group in todo:
        res = outputs(tools, group)
        if mode == "generate":
            os.makedirs(expected, exist_ok=True)
            for name, text in res.items():
                with open(os.path.join(expected, name), "w") as f:
                    f.write(text)
            print("golden: wrote %d files for %s" % (len(res), group))
            continue
        want = sorted(n for n in os.listdir(expected) if n.split(".")[0] == TABLES[groups().index(group)][1])
        if sorted(res) != want:
            print("golden %s: outputs differ in name: missing %s, new %s" % (group, sorted(set(want) - set(res)), sorted(set(res) - set(want))))
            failed += 1
        for name in want:
            with open(os.path.join(expected, name)) as f:
                text = f.read()
            if res.get(name) != text:
                failed += 1
                print("golden %s: %s differs" % (group, name))
                got = (res.get(name) or "").splitlines()
                for i, line in enumerate(text.splitlines()):
                    if i >= len(got) or got[i] != line:
                        print("  line %d\n  want: %s\n  got:  %s" % (i + 1, line[:300], got[i][:300] if i < len(got) else "(none)"))
                        break
        print("golden %s: %d outputs checked" % (group, len(want)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
