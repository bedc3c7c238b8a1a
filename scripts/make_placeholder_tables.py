#!/usr/bin/python3
"""Writes data/placeholder_calibration.csv and data/placeholder_validation.csv.

A stated, smooth, non-polynomial distortion of a CAVE-sized volume in feet (see data/README.md).
Deterministic: rerunning writes the same files. Plain Python 3, no numpy.
"""
import math
import os
import random

T = (0.06, 8.42, -2.32)   # transmitter, CAVE coordinates (ft), as in the seed paper
B = (0.0, 0.0, 4.0)       # centre of the metal lump (floor, back of the CAVE)
SIGMA = 2.5               # lump width (ft)


def bump(p):
    d2 = sum((p[i] - B[i]) ** 2 for i in range(3))
    return math.exp(-d2 / (2 * SIGMA ** 2))


def measured_position(p):
    r = math.sqrt(sum((p[i] - T[i]) ** 2 for i in range(3)))
    s = 1 + 0.015 * r                     # range-dependent gain error
    q = [T[i] + (p[i] - T[i]) * s for i in range(3)]
    q[1] += 1.2 * bump(p)                 # floor metal pulls readings up
    q[0] += 0.4 * bump(p) * (p[0] - B[0]) / SIGMA
    return q


def error_rotation_vector(p):
    g = bump(p)
    return (0.20 * g, 0.04 * (p[0] - T[0]) / 5.0, 0.10 * g)  # radians


def rodrigues(w):
    th = math.sqrt(sum(c * c for c in w))
    if th < 1e-15:
        return [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    k = [c / th for c in w]
    K = [[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]]
    K2 = [[sum(K[i][m] * K[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
    return [[(1 if i == j else 0) + math.sin(th) * K[i][j] + (1 - math.cos(th)) * K2[i][j]
             for j in range(3)] for i in range(3)]


def seed_angles_deg(R):
    # M = R^T; azimuth = atan2(M12, M11), elevation = -asin(M13), roll = atan2(M23, M33)
    M = [[R[j][i] for j in range(3)] for i in range(3)]
    return (math.degrees(math.atan2(M[0][1], M[0][0])),
            math.degrees(-math.asin(max(-1.0, min(1.0, M[0][2])))),
            math.degrees(math.atan2(M[1][2], M[2][2])))


def rows(points, rng):
    out = []
    for p in points:
        q = measured_position(p)
        q = [c + rng.gauss(0, 0.005) for c in q]          # tracker noise, 0.005 ft
        E = rodrigues(error_rotation_vector(p))           # R_true = E R_meas, R_true = I
        R_meas = [[E[j][i] for j in range(3)] for i in range(3)]
        a = [c + rng.gauss(0, 0.1) for c in seed_angles_deg(R_meas)]  # 0.1 deg noise
        out.append(list(p) + q + a)
    return out


def write(path, header_comment, data):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        for line in header_comment:
            f.write("# " + line + "\n")
        f.write("true_x,true_y,true_z,meas_x,meas_y,meas_z,meas_azimuth,meas_elevation,meas_roll\n")
        for r in data:
            f.write(",".join("%.6f" % v for v in r) + "\n")
    os.replace(tmp, path)


def main():
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data")
    rng = random.Random(20261213)
    cal = [(x, y, z) for x in (-4, -2, 0, 2, 4) for y in (2, 4, 6, 8) for z in (-4, -2, 0, 2, 4)]
    val = [(-3.49 + i, 5.0, -3.5 + j) for i in range(8) for j in range(8)]
    note = ["placeholder table made by scripts/make_placeholder_tables.py; lengths in ft, angles in deg",
            "true orientation (0,0,0) at every station (omitted true_ angle columns), as in the seed paper"]
    write(os.path.join(here, "placeholder_calibration.csv"), note + ["calibration: 2 ft grid from (-4,2,-4), 100 stations"], rows(cal, rng))
    write(os.path.join(here, "placeholder_validation.csv"), note + ["validation: 64 points at y = 5 ft, 1 ft apart from (-3.49,5,-3.5)"], rows(val, rng))


if __name__ == "__main__":
    main()
