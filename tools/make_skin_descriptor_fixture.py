#!/usr/bin/python3
"""Writes tests/fixtures/skin_descriptors.json: numpy reference values of the skin descriptor
vector (features/skin_descriptors.hpp, Kaboli et al. 2015 eqs. 1-4) on seeded records.

Run with Debian's interpreter (it has numpy):
    /usr/bin/python3 tools/make_skin_descriptor_fixture.py [--out tests/fixtures/skin_descriptors.json]

Each case is one record of `arms` x `cells_per_arm` cells with 3 accelerometer axes and n samples
(channel-major: channel = cell * 3 + axis, cell = arm * cells_per_arm + i): gravity on one axis,
a sinusoid, white noise and a per-cell gain, so the three axes are correlated differently. The
expected vector is part-major (activity, mobility, complexity, correlation), then arm, then axis
or axis pair (xy, xz, yz), each value the mean over the arm's cells of
  activity   = np.var(s)
  mobility   = sqrt(np.var(np.diff(s)) / np.var(s))
  complexity = mobility(np.diff(s)) / mobility(s)
  correlation = np.corrcoef(s_a, s_b)[0, 1]
"""
import argparse
import json
import pathlib

import numpy as np

SEED = 61214


def mobility(s):
    return np.sqrt(np.var(np.diff(s)) / np.var(s))


def record(rng, arms, cells, n):
    t = np.arange(n) / 250.0
    data = np.empty((arms * cells * 3, n))
    for c in range(arms * cells):
        f = rng.uniform(5.0, 60.0)
        common = np.sin(2 * np.pi * f * t + rng.uniform(0, 6.28))
        gain = rng.uniform(0.2, 3.0)
        for a in range(3):
            mix = rng.uniform(-1.0, 1.0)
            data[c * 3 + a] = 9.81 * (a == 2) + gain * (mix * common + rng.normal(0.0, 0.3 + 0.2 * a, n))
    return data


def expected(data, arms, cells):
    per_part = arms * 3
    out = np.zeros(4 * per_part)
    for arm in range(arms):
        acc = np.zeros((4, 3))
        for k in range(cells):
            c = arm * cells + k
            ch = [data[c * 3 + a] for a in range(3)]
            for a in range(3):
                s = ch[a]
                acc[0, a] += np.var(s)
                acc[1, a] += mobility(s)
                acc[2, a] += mobility(np.diff(s)) / mobility(s)
            for q, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)]):
                acc[3, q] += np.corrcoef(ch[i], ch[j])[0, 1]
        acc /= cells
        for p in range(4):
            out[p * per_part + arm * 3: p * per_part + arm * 3 + 3] = acc[p]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="tests/fixtures/skin_descriptors.json")
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    cases = []
    for arms, cells, n in [(2, 7, 120), (1, 1, 40), (2, 3, 60)]:
        data = record(rng, arms, cells, n)
        cases.append({"arms": arms, "cells_per_arm": cells, "n": n, "data": data.reshape(-1).tolist(),
                      "expected": expected(data, arms, cells).tolist()})
    pathlib.Path(args.out).write_text(json.dumps({"numpy_version": np.__version__, "cases": cases}) + "\n")


if __name__ == "__main__":
    main()
