#!/usr/bin/python3
"""Writes tests/fixtures/svm_grid_sklearn.json: scikit-learn GridSearchCV reference for
eval::SvmGridSearch (the skin-vibration method's CV grid search, issue 6).

Run with Debian's interpreter (it has numpy and scikit-learn):
    /usr/bin/python3 tools/make_svm_grid_fixture.py [--out tests/fixtures/svm_grid_sklearn.json]

A seeded 3-class problem (overlapping gaussian clusters, 60 rows x 4 features on different
scales), explicit fold assignments (2 repeats of 5 folds: a seeded permutation dealt round-robin;
the assignment itself is in the fixture, so the C++ side uses the same splits), and a 4 x 3 grid
of C and gamma. The estimator is Pipeline(StandardScaler(), SVC(kernel="rbf", tol=1e-3)), scored
by accuracy; the fixture holds mean_test_score and std_test_score per cell in C-major order and
the index of the best cell (GridSearchCV's best_index_).
"""
import argparse
import json
import pathlib

import numpy as np
import sklearn
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

SEED = 20261214
ROWS, DIM, CLASSES, FOLDS, REPEATS = 60, 4, 3, 5, 2
C_VALUES = [0.5, 2.0, 8.0, 32.0]
GAMMA_VALUES = [0.05, 0.25, 1.0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="tests/fixtures/svm_grid_sklearn.json")
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    y = np.arange(ROWS) % CLASSES
    centres = rng.normal(0.0, 1.0, (CLASSES, DIM))
    scales = np.array([1.0, 10.0, 0.1, 3.0])
    x = (centres[y] + rng.normal(0.0, 0.9, (ROWS, DIM))) * scales
    assignments = []
    splits = []
    for _ in range(REPEATS):
        perm = rng.permutation(ROWS)
        fold = np.empty(ROWS, dtype=int)
        fold[perm] = np.arange(ROWS) % FOLDS
        assignments.append(fold.tolist())
        for f in range(FOLDS):
            splits.append((np.flatnonzero(fold != f), np.flatnonzero(fold == f)))
    pipe = Pipeline([("scale", StandardScaler()), ("svc", SVC(kernel="rbf", tol=1e-3))])
    # C-major order: C outer, gamma inner (ParameterGrid sorts keys: svc__C before svc__gamma).
    search = GridSearchCV(pipe, {"svc__C": C_VALUES, "svc__gamma": GAMMA_VALUES}, cv=splits, scoring="accuracy")
    search.fit(x, y)
    params = search.cv_results_["params"]
    for k, p in enumerate(params):
        assert p["svc__C"] == C_VALUES[k // len(GAMMA_VALUES)] and p["svc__gamma"] == GAMMA_VALUES[k % len(GAMMA_VALUES)]
    out = {
        "sklearn_version": sklearn.__version__,
        "rows": ROWS, "dim": DIM, "num_classes": CLASSES,
        "x": x.reshape(-1).tolist(), "y": y.tolist(),
        "assignments": assignments,
        "C": C_VALUES, "gamma": GAMMA_VALUES,
        "mean_test_score": search.cv_results_["mean_test_score"].tolist(),
        "std_test_score": search.cv_results_["std_test_score"].tolist(),
        "best_index": int(search.best_index_),
    }
    pathlib.Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
