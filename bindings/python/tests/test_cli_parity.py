"""Parity of every estimator with the command-line tool on real data (heavy: release preset).

`underfoot evaluate --recipe recipes/hapmat.toml --quick --model M --export-windows W` writes the
windows it cross-validated, their features and their folds. Fitting the Python estimator with the
parameters the CLI used for each fold (the --quick caps and the per-fold seed offset of
src/pipelines/recipe_eval.cpp, ModelFor) on the same rows must give exactly the CLI's accuracy
under protocol (a) of the full view: the same C++ code, reached through the bindings.
"""

import csv
import json
import subprocess

import numpy as np
import pytest

import underfoot

pytestmark = pytest.mark.heavy

# The model's Python estimator and its parameters for fold k of repetition 0 under --quick.
MODELS = {
    "random_forest": lambda k: underfoot.RandomForestClassifier(num_trees=20, seed=1 + k, threads=2),
    "gaussian_nb": lambda k: underfoot.GaussianNBClassifier(),
    "knn": lambda k: underfoot.KNNClassifier(),
    "svm": lambda k: underfoot.SVMClassifier(seed=1 + k),
    "mlp": lambda k: underfoot.MLPClassifier(epochs=50, seed=1 + k),
    "logistic_regression": lambda k: underfoot.LogisticRegressionClassifier(),
    "decision_tree": lambda k: underfoot.DecisionTreeClassifier(seed=1 + k),
    "xgboost": lambda k: underfoot.XGBoostClassifier(num_rounds=20, seed=1 + k),
}


def read_windows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    first = header.index("fold_b_required") + 1
    col = {n: i for i, n in enumerate(header)}
    full = [r for r in body if r[col["fold_a_full"]] != "-1"]
    X = np.array([[float(v) if v else np.nan for v in r[first:]] for r in full])
    labels = np.array([r[col["label"]] for r in full])
    folds = np.array([int(r[col["fold_a_full"]]) for r in full])
    return X, labels, folds


@pytest.mark.parametrize("model", list(MODELS))
def test_estimator_equals_cli_protocol_a(model, cli, source_dir, shared_data, tmp_path):
    data = shared_data / "hapmat_imu_texture"  # HapMat: 1200 windows, so that the SVM takes seconds, not minutes
    out = tmp_path / "result.json"
    windows = tmp_path / "windows.csv"
    subprocess.run([str(cli), "-q", "evaluate", "--recipe", str(source_dir / "recipes" / "hapmat.toml"), "--data", str(data), "--quick",
                    "--model", model, "--json", str(out), "--html", "", "--export-windows", str(windows)], check=True,
                   stdout=subprocess.DEVNULL)
    result = json.loads(out.read_text())
    want = result["views"]["full"]["protocols"]["a"]["accuracy"]
    X, labels, folds = read_windows(windows)
    assert np.isfinite(X).all(), "the full view has every stream: no empty feature"
    y = np.array([result["classes"].index(name) for name in labels])  # the recipe's class order
    correct = 0
    for k in np.unique(folds):
        train, test = folds != k, folds == k
        assert len(np.unique(y[train])) == len(result["classes"])
        est = MODELS[model](int(k)).fit(X[train], y[train])
        correct += int((est.predict(X[test]) == y[test]).sum())
    got = correct / len(y)
    print(f"{model}: CLI {100 * want:.4f} %, Python {100 * got:.4f} % on {len(y)} windows")
    assert got == want
