#!/usr/bin/python3
"""Writes tests/fixtures/detectors.json: reference values for the unknown-surface detectors of the
wheel-energy method (MLP, logistic regression, decision tree, xgboost; tests/models/mlp_test.cpp,
logistic_regression_test.cpp, decision_tree_test.cpp, xgboost_test.cpp).

Run with Debian's interpreter (numpy, scikit-learn 1.2, xgboost 1.7):
    /usr/bin/python3 tools/make_detector_fixture.py [--out tests/fixtures/detectors.json]

Contents:
- "mlp_hand": a 2-input, one hidden layer of 2 ReLU units, 2-class softmax net with given weights
  and a batch of 3 rows, and, computed here independently in numpy: the forward pass, the loss
  (mean cross-entropy + alpha / (2 B) ||W||^2, sklearn's), its gradient and one Adam step
  (Kingma & Ba 2015, Algorithm 1).
- "problem": a seeded 3-class make_classification problem (train / test), features on different
  scales, for the sklearn MLPClassifier accuracy, LogisticRegression coefficients and
  probabilities (on StandardScaler-ed features) and xgboost probabilities.
- "tree_problem": integer features with few distinct values (so the forest trainer's binning is
  exact), with sklearn DecisionTreeClassifier predictions and probabilities.
"""
import argparse
import json
import pathlib

import numpy as np
import sklearn
import xgboost as xgb
from sklearn.datasets import make_classification
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier

SEED = 20241214


def Rows(a):
    return [[float(v) for v in row] for row in np.asarray(a)]


def MlpHand():
    # Given weights (sklearn layout: W[l] is fan_in x fan_out).
    W0 = np.array([[0.5, -0.3], [0.2, 0.8]])
    b0 = np.array([0.1, -0.2])
    W1 = np.array([[1.0, -1.0], [-0.5, 0.7]])
    b1 = np.array([0.05, -0.05])
    X = np.array([[1.0, 2.0], [-1.0, 0.5], [0.3, -0.7]])
    y = np.array([0, 1, 1])
    alpha = 0.1
    B = len(y)
    # Forward: z0 = X W0 + b0, h = relu(z0), z1 = h W1 + b1, p = softmax(z1).
    z0 = X @ W0 + b0
    h = np.maximum(z0, 0.0)
    z1 = h @ W1 + b1
    e = np.exp(z1 - z1.max(axis=1, keepdims=True))
    p = e / e.sum(axis=1, keepdims=True)
    T = np.eye(2)[y]
    loss = -np.mean(np.log(p[np.arange(B), y])) + alpha / (2 * B) * (np.sum(W0 ** 2) + np.sum(W1 ** 2))
    # Backward: d1 = (p - T) / B; gW1 = h^T d1 + alpha/B W1; gb1 = sum d1; d0 = d1 W1^T * 1[z0 > 0].
    d1 = (p - T) / B
    gW1 = h.T @ d1 + alpha / B * W1
    gb1 = d1.sum(axis=0)
    d0 = (d1 @ W1.T) * (z0 > 0)
    gW0 = X.T @ d0 + alpha / B * W0
    gb0 = d0.sum(axis=0)
    # One Adam step from zero moments, t = 1 (Algorithm 1).
    lr, b1_, b2_, eps = 1e-3, 0.9, 0.999, 1e-8

    def Adam(theta, g):
        m = (1 - b1_) * g
        v = (1 - b2_) * g * g
        m_hat = m / (1 - b1_)
        v_hat = v / (1 - b2_)
        return theta - lr * m_hat / (np.sqrt(v_hat) + eps)

    return {
        "W0": Rows(W0), "b0": b0.tolist(), "W1": Rows(W1), "b1": b1.tolist(), "X": Rows(X), "y": y.tolist(), "alpha": alpha,
        "hidden": Rows(h), "proba": Rows(p), "loss": float(loss),
        "grad_W0": Rows(gW0), "grad_b0": gb0.tolist(), "grad_W1": Rows(gW1), "grad_b1": gb1.tolist(),
        "adam_W0": Rows(Adam(W0, gW0)), "adam_b0": Adam(b0, gb0).tolist(), "adam_W1": Rows(Adam(W1, gW1)),
        "adam_b1": Adam(b1, gb1).tolist(),
    }


def Problem():
    X, y = make_classification(n_samples=500, n_features=6, n_informative=4, n_redundant=1, n_classes=3,
                               n_clusters_per_class=1, class_sep=1.0, flip_y=0.03, random_state=SEED % 2**31)
    X = X * np.array([1.0, 10.0, 0.1, 3.0, 100.0, 0.5]) + np.array([0.0, 5.0, -1.0, 2.0, 50.0, 0.0])
    X = np.round(X, 6)
    return X[:300], y[:300], X[300:], y[300:]


def TreeProblem(rng):
    n_train, n_test = 400, 200
    X = rng.integers(0, 6, size=(n_train + n_test, 5)).astype(float)
    score = X[:, 0] + 0.7 * X[:, 1] - 0.5 * X[:, 2] + rng.normal(0, 1.0, size=len(X))
    y = np.digitize(score, [1.5, 4.0])
    return X[:n_train], y[:n_train], X[n_train:], y[n_train:]


def XgbParams(case, k):
    return {"objective": "multi:softprob", "num_class": k, "max_depth": case["max_depth"], "eta": case["eta"],
            "subsample": case["subsample"], "colsample_bytree": case["colsample"], "min_child_weight": case["min_child_weight"],
            "lambda": case["lambda"], "seed": case["seed"], "nthread": 1, "tree_method": "hist", "verbosity": 0}


def Main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = pathlib.Path(__file__).resolve().parent.parent
    parser.add_argument("--out", default=str(root / "tests" / "fixtures" / "detectors.json"))
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)

    Xtr, ytr, Xte, yte = Problem()
    scaler = StandardScaler().fit(Xtr)
    Ztr, Zte = scaler.transform(Xtr), scaler.transform(Xte)

    mlp_acc = []
    for seed in range(5):
        mlp = MLPClassifier(hidden_layer_sizes=(32, 32), activation="relu", solver="adam", alpha=1e-4, batch_size=32,
                            learning_rate_init=1e-3, max_iter=100, n_iter_no_change=100, tol=0.0, random_state=seed)
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mlp.fit(Ztr, ytr)
        mlp_acc.append(float(np.mean(mlp.predict(Zte) == yte)))

    # sklearn's lbfgs stops on its ftol (64 eps relative decrease) long before tol: its gradient is
    # still ~1e-3 here. newton-cg with the same tol reaches ~1e-7, so it is the tight reference; both
    # are stored, with the largest gradient component of sklearn's objective at their solution.
    def MaxGradient(W, b, C):
        S = Ztr @ W.T + b
        S -= S.max(axis=1, keepdims=True)
        P = np.exp(S)
        P /= P.sum(axis=1, keepdims=True)
        D = P - np.eye(W.shape[0])[ytr]
        return float(max(np.abs(C * D.T @ Ztr + W).max(), np.abs(C * D.sum(axis=0)).max()))

    logreg = []
    for C in (1.0, 0.05):
        case = {"C": C}
        for solver in ("newton-cg", "lbfgs"):
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                lr = LogisticRegression(multi_class="multinomial", solver=solver, C=C, tol=1e-14, max_iter=100000).fit(Ztr, ytr)
            case[solver.replace("-", "_")] = {
                "coef": Rows(lr.coef_), "intercept": lr.intercept_.tolist(), "n_iter": int(lr.n_iter_[0]),
                "max_gradient": MaxGradient(lr.coef_, lr.intercept_, C), "proba": Rows(lr.predict_proba(Zte)),
                "accuracy": float(np.mean(lr.predict(Zte) == yte))}
        logreg.append(case)

    xgb_cases = []
    dtrain = xgb.DMatrix(Xtr, label=ytr)
    dtest = xgb.DMatrix(Xte)
    for case in ({"num_rounds": 20, "max_depth": 6, "eta": 0.3, "subsample": 1.0, "colsample": 1.0, "min_child_weight": 1.0,
                  "lambda": 1.0, "seed": 1},
                 {"num_rounds": 15, "max_depth": 3, "eta": 0.2, "subsample": 0.8, "colsample": 0.7, "min_child_weight": 2.0,
                  "lambda": 0.5, "seed": 7}):
        bst = xgb.train(XgbParams(case, 3), dtrain, num_boost_round=case["num_rounds"])
        proba = bst.predict(dtest)
        margin = bst.predict(dtest, output_margin=True)
        xgb_cases.append({**case, "proba": Rows(proba), "margin": Rows(margin),
                          "accuracy": float(np.mean(np.argmax(proba, axis=1) == yte))})

    Ttr, tytr, Tte, tyte = TreeProblem(rng)
    trees = []
    for max_depth in (4, None):
        dt = DecisionTreeClassifier(criterion="gini", max_depth=max_depth, random_state=0).fit(Ttr, tytr)
        trees.append({"max_depth": 0 if max_depth is None else max_depth, "predict_test": dt.predict(Tte).tolist(),
                      "predict_train": dt.predict(Ttr).tolist(), "proba_test": Rows(dt.predict_proba(Tte)),
                      "node_count": int(dt.tree_.node_count), "depth": int(dt.get_depth()),
                      "accuracy": float(np.mean(dt.predict(Tte) == tyte))})

    fixture = {
        "description": "reference values for the MLP, logistic regression, decision tree and xgboost classifiers; "
                       "generated by tools/make_detector_fixture.py",
        "sklearn_version": sklearn.__version__, "xgboost_version": xgb.__version__, "numpy_version": np.__version__,
        "mlp_hand": MlpHand(),
        "problem": {"num_classes": 3, "train_x": Rows(Xtr), "train_y": ytr.tolist(), "test_x": Rows(Xte), "test_y": yte.tolist(),
                    "sklearn_mlp_accuracy": mlp_acc, "logistic_regression": logreg, "xgboost": xgb_cases},
        "tree_problem": {"num_classes": 3, "train_x": Rows(Ttr), "train_y": tytr.tolist(), "test_x": Rows(Tte),
                         "test_y": tyte.tolist(), "trees": trees},
    }
    out = pathlib.Path(args.out)
    out.write_text(json.dumps(fixture, separators=(",", ":")) + "\n")
    print(f"wrote {out} ({out.stat().st_size} bytes); sklearn MLP accuracy {np.mean(mlp_acc):.3f} {mlp_acc}; "
          f"logreg {[(c['newton_cg']['accuracy'], c['newton_cg']['max_gradient'], c['lbfgs']['max_gradient']) for c in logreg]}; "
          f"xgboost {[c['accuracy'] for c in xgb_cases]}; trees {[(t['accuracy'], t['node_count']) for t in trees]}")


if __name__ == "__main__":
    Main()
