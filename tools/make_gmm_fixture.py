#!/usr/bin/python3
"""Writes tests/fixtures/gmm_sklearn.json: scikit-learn GaussianMixture reference outputs.

Run with Debian's interpreter (it has numpy and scikit-learn):
    /usr/bin/python3 tools/make_gmm_fixture.py [--out tests/fixtures/gmm_sklearn.json]

Two data sets, both rounded to 4 decimals so that the file holds the exact doubles sklearn saw:

* "overlap": 200 rows x 3 features from 3 overlapping gaussian clusters (interleaved), 8 held-out
  points, and an explicit start (weights_init, means_init, and precisions_init = the inverse of
  the start covariances, which the fixture also holds as "covariances_init" because
  train::FitGaussianMixture takes covariances). Cases: covariance_type "full" and "diag" with tol=0
  and max_iter=40 (sklearn and ours both run exactly 40 iterations), and "full" / "diag" with
  tol=1e-4 and max_iter=500 (the stopping iteration must agree; the script checks that the last
  change of the lower bound is not within 1% of tol, so rounding cannot move it). Each case holds
  weights_, means_, covariances_ (full: k x d x d, diag: k x d, flattened row-major), lower_bound_,
  n_iter_, converged_, score_samples on the data and on the held-out points, score, predict on
  both, and predict_proba on the held-out points.
* "separated": 150 rows x 2 features from 3 well separated clusters; sklearn's fit with
  init_params="k-means++", n_init=10, tol=1e-10, max_iter=1000, random_state=0, full covariances:
  its lower_bound_, score and labels (the test compares our own k-means++ start against it, up to
  a permutation of the components).
"""
import argparse
import json
import pathlib
import warnings

import numpy as np
import sklearn
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

SEED = 20240917


def flat(a):
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def overlap_data(rng):
    centres = np.array([[0.0, 0.0, 0.0], [2.0, 1.0, -1.0], [0.5, 2.5, 1.0]])
    covs = [
        np.array([[1.0, 0.3, 0.0], [0.3, 0.8, 0.2], [0.0, 0.2, 0.6]]),
        np.array([[0.7, -0.2, 0.1], [-0.2, 1.1, 0.0], [0.1, 0.0, 0.9]]),
        np.diag([0.5, 0.6, 1.2]),
    ]
    rows = []
    for i in range(200):
        c = i % 3
        rows.append(rng.multivariate_normal(centres[c], covs[c]))
    X = np.round(np.array(rows), 4)
    held_out = np.round(rng.uniform(-2.5, 4.0, size=(8, 3)), 4)
    return X, held_out


def explicit_start(X):
    # Deliberately rough: three data rows as means, the overall covariance shrunk, unequal weights.
    weights = np.array([0.5, 0.3, 0.2])
    means = X[[0, 1, 2]].copy()
    base = np.cov(X.T, bias=True) * 0.5
    covs = np.stack([base + np.eye(3) * 0.1 * (c + 1) for c in range(3)])
    return weights, means, covs


def fit_case(X, held_out, start, cov_type, tol, max_iter):
    weights, means, covs = start
    if cov_type == "full":
        cov_init = covs
        precisions = np.stack([np.linalg.inv(c) for c in covs])
    else:
        cov_init = np.stack([np.diag(c) for c in covs])
        precisions = 1.0 / cov_init
    gm = GaussianMixture(n_components=3, covariance_type=cov_type, tol=tol, max_iter=max_iter, reg_covar=1e-6,
                         weights_init=weights, means_init=means, precisions_init=precisions)
    gm.fit(X)
    if tol > 0:
        # Refit with one iteration fewer to see the last change of the lower bound.
        assert gm.converged_, "the tol case must converge"
        gm_prev = GaussianMixture(n_components=3, covariance_type=cov_type, tol=0.0, max_iter=gm.n_iter_ - 1,
                                  reg_covar=1e-6, weights_init=weights, means_init=means, precisions_init=precisions)
        gm_prev.fit(X)
        change = abs(gm.lower_bound_ - gm_prev.lower_bound_)
        assert change < 0.99 * tol, (change, tol)
        # and the previous iteration's change was clearly above tol
        gm_prev2 = GaussianMixture(n_components=3, covariance_type=cov_type, tol=0.0, max_iter=gm.n_iter_ - 2,
                                   reg_covar=1e-6, weights_init=weights, means_init=means, precisions_init=precisions)
        gm_prev2.fit(X)
        prev_change = abs(gm_prev.lower_bound_ - gm_prev2.lower_bound_)
        assert prev_change > 1.01 * tol, (prev_change, tol)
        print(f"{cov_type} tol={tol}: stops at n_iter={gm.n_iter_}, last change {change:.3e}, previous {prev_change:.3e}")
    return {
        "covariance_type": cov_type,
        "tol": tol,
        "max_iter": max_iter,
        "covariances_init": flat(cov_init),
        "weights": flat(gm.weights_),
        "means": flat(gm.means_),
        "covariances": flat(gm.covariances_),
        "lower_bound": float(gm.lower_bound_),
        "n_iter": int(gm.n_iter_),
        "converged": bool(gm.converged_),
        "score_samples": flat(gm.score_samples(X)),
        "score": float(gm.score(X)),
        "predict": [int(v) for v in gm.predict(X)],
        "held_out_score_samples": flat(gm.score_samples(held_out)),
        "held_out_predict": [int(v) for v in gm.predict(held_out)],
        "held_out_predict_proba": flat(gm.predict_proba(held_out)),
    }


def separated_data(rng):
    centres = np.array([[0.0, 0.0], [8.0, 1.0], [3.0, 9.0]])
    rows = []
    for i in range(150):
        c = i % 3
        rows.append(rng.normal(centres[c], [1.0, 0.7]))
    return np.round(np.array(rows), 4)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent.parent / "tests/fixtures/gmm_sklearn.json"))
    args = parser.parse_args()
    # tol=0 runs a fixed number of iterations on purpose.
    warnings.simplefilter("ignore", ConvergenceWarning)
    rng = np.random.default_rng(SEED)
    X, held_out = overlap_data(rng)
    start = explicit_start(X)
    cases = [
        fit_case(X, held_out, start, "full", 0.0, 40),
        fit_case(X, held_out, start, "diag", 0.0, 40),
        fit_case(X, held_out, start, "full", 1e-4, 500),
        fit_case(X, held_out, start, "diag", 1e-4, 500),
    ]
    S = separated_data(rng)
    gm = GaussianMixture(n_components=3, covariance_type="full", init_params="k-means++", n_init=10, tol=1e-10,
                         max_iter=1000, random_state=0)
    labels = gm.fit_predict(S)
    assert gm.converged_
    out = {
        "generator": "tools/make_gmm_fixture.py",
        "sklearn_version": sklearn.__version__,
        "numpy_version": np.__version__,
        "overlap": {
            "rows": int(X.shape[0]),
            "dim": int(X.shape[1]),
            "n_components": 3,
            "reg_covar": 1e-6,
            "X": flat(X),
            "held_out": flat(held_out),
            "weights_init": flat(start[0]),
            "means_init": flat(start[1]),
            "cases": cases,
        },
        "separated": {
            "rows": int(S.shape[0]),
            "dim": int(S.shape[1]),
            "n_components": 3,
            "X": flat(S),
            "lower_bound": float(gm.lower_bound_),
            "score": float(gm.score(S)),
            "labels": [int(v) for v in labels],
        },
    }
    path = pathlib.Path(args.out)
    path.write_text(json.dumps(out, separators=(",", ":")) + "\n")
    print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
