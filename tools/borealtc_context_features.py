#!/usr/bin/python3
"""Experiment behind a finding in docs/borealtc.md (not part of the pipeline): does appending each
feature minus its causal running mean since the start of the run help protocol (b)?

    underfoot evaluate --recipe recipes/borealtc.toml --data ../shared/data/borealtc_husky \
        --export-windows out/windows.csv
    /usr/bin/python3 tools/borealtc_context_features.py out/windows.csv

Prints the (b) accuracy of RandomForestClassifier(100 trees, random_state=0) on the view-full
windows with the exported folds: on the features as exported, on per-run standardised features
(non-causal), and on the features plus their deviation from the running mean.
"""
import sys

import numpy as np
from sklearn.ensemble import RandomForestClassifier

from windows_csv import ReadWindowsCsv


def CrossValidate(X, y, fold):
    pred = np.zeros(len(y), dtype=np.int64)
    for k in np.unique(fold):
        tr, te = fold != k, fold == k
        pred[te] = RandomForestClassifier(100, n_jobs=2, random_state=0).fit(X[tr], y[tr]).predict(X[te])
    return float(np.mean(pred == y))


def main():
    W = ReadWindowsCsv(sys.argv[1])
    m = W["fold_b_full"] >= 0
    X, run, fold = W["X"][m], W["run"][m], W["fold_b_full"][m]
    classes = sorted(set(W["label"][m]))
    y = np.array([classes.index(c) for c in W["label"][m]])
    z, centred = X.copy(), X.copy()
    for r in np.unique(run):
        i = run == r  # the export lists a run's windows in time order
        z[i] = (X[i] - X[i].mean(0)) / (X[i].std(0) + 1e-9)
        centred[i] = X[i] - np.cumsum(X[i], 0) / np.arange(1, i.sum() + 1)[:, None]
    print(f"(b), view full: as exported {100 * CrossValidate(X, y, fold):.1f} %, "
          f"per-run standardised {100 * CrossValidate(z, y, fold):.1f} %, "
          f"plus deviation from the running mean {100 * CrossValidate(np.hstack([X, centred]), y, fold):.1f} %")


if __name__ == "__main__":
    main()
