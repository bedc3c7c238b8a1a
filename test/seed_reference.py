#!/usr/bin/python3
"""Independent implementation of the seed paper's method, to check emtc's euler mode against.

Written from the paper alone: monomials x^p y^q z^r (p+q+r <= order) of the raw measured
coordinates (no normalisation), least squares by numpy (SVD), position x~ = x + sum c_j ...,
angle errors alpha* = -alpha (true orientation 0), M~ = M M*, angles by the paper's extraction.

usage: seed_reference.py EMTC_FIT EMTC_EVAL CAL.csv VAL.csv UNIT ORDER WORKDIR
Fits with emtc_fit --rotation euler, evaluates with emtc_eval --residuals (raw polynomials: --out-of-volume extrapolate), and compares every
corrected coordinate and angle with this implementation; exits 1 if any differs by more than 1e-6.
"""
import csv
import math
import os
import subprocess
import sys

import numpy as np


def read_table(path):
    rows = [r for r in csv.reader(l for l in open(path) if l.strip() and not l.startswith("#"))]
    head, body = rows[0], rows[1:]
    col = {name.strip(): i for i, name in enumerate(head)}
    get = lambda r, n: float(r[col[n]])
    meas = np.array([[get(r, "meas_x"), get(r, "meas_y"), get(r, "meas_z")] for r in body])
    true = np.array([[get(r, "true_x"), get(r, "true_y"), get(r, "true_z")] for r in body])
    ang = np.radians([[get(r, "meas_azimuth"), get(r, "meas_elevation"), get(r, "meas_roll")] for r in body])
    return meas, true, ang


def design(p, order):
    cols = []
    for a in range(order + 1):
        for b in range(order + 1 - a):
            for c in range(order + 1 - a - b):
                cols.append(p[:, 0] ** a * p[:, 1] ** b * p[:, 2] ** c)
    return np.stack(cols, axis=1)


def seed_matrix(a, b, g):
    ca, sa, cb, sb, cg, sg = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(g), math.sin(g)
    return np.array([[cb * ca, cb * sa, -sb],
                     [sg * sb * ca - cg * sa, cg * ca + sg * sb * sa, sg * cb],
                     [sg * sa + cg * sb * ca, cg * sb * sa - sg * ca, cg * cb]])


def main():
    fit, evl, cal_csv, val_csv, unit, order, work = sys.argv[1:8]
    order = int(order)
    os.makedirs(work, exist_ok=True)
    cal_yaml, res_csv = work + "/ref_cal.yaml", work + "/ref_res.csv"
    subprocess.run([fit, cal_csv, "-o", cal_yaml, "--order", str(order), "--rotation", "euler",
                    "--length-unit", unit], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([evl, cal_yaml, val_csv, "--residuals", res_csv, "--out-of-volume", "extrapolate"], check=True, stdout=subprocess.DEVNULL)

    meas, true, ang = read_table(cal_csv)
    a = design(meas, order)
    coef_pos = np.linalg.lstsq(a, true - meas, rcond=None)[0]
    coef_ang = np.linalg.lstsq(a, -ang, rcond=None)[0]

    vmeas, _, vang = read_table(val_csv)
    av = design(vmeas, order)
    corr_pos = vmeas + av @ coef_pos
    star = av @ coef_ang
    corr_ang = []
    for i in range(len(vmeas)):
        mt = seed_matrix(*vang[i]) @ seed_matrix(*star[i])
        corr_ang.append([math.atan2(mt[0, 1], mt[0, 0]), -math.asin(mt[0, 2]), math.atan2(mt[1, 2], mt[2, 2])])
    corr_ang = np.degrees(corr_ang)

    rows = [r for r in csv.DictReader(l for l in open(res_csv) if not l.startswith("#"))]
    emtc_pos = np.array([[float(r["corr_x"]), float(r["corr_y"]), float(r["corr_z"])] for r in rows])
    emtc_ang = np.array([[float(r["corr_azimuth"]), float(r["corr_elevation"]), float(r["corr_roll"])] for r in rows])
    dp = np.abs(emtc_pos - corr_pos).max()
    da = np.abs((emtc_ang - corr_ang + 180) % 360 - 180).max()
    ok = dp < 1e-6 and da < 1e-6
    print("order %d: max |emtc - reference| position %.3g %s, angle %.3g deg -> %s"
          % (order, dp, unit, da, "ok" if ok else "MISMATCH"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
