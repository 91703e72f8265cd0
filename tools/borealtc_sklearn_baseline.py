#!/usr/bin/python3
"""scikit-learn baseline for BorealTC, side by side with Underfoot on identical windows and folds.

Run with Debian's interpreter (it has numpy, scipy and scikit-learn):
    /usr/bin/python3 tools/borealtc_sklearn_baseline.py --data ../shared/data/borealtc_husky \
        --windows windows.csv [--result result.json] [--trees 100] [--out baseline.json]
    /usr/bin/python3 tools/borealtc_sklearn_baseline.py --data ../shared/data/borealtc_husky \
        --windows windows.csv --parity-out tests/fixtures/borealtc_parity.json

windows.csv is `underfoot evaluate --recipe recipes/borealtc.toml --export-windows` output
(format: docs/recipes.md); result.json its `--json` output.

Baseline mode. For every window row (run, start_s, end_s, fold columns) the plain statistics of
each raw channel are computed from the raw files on their native samples (start_s <= t <= end_s,
widened by --time-eps for the decimal rounding of the CSV): mean, std (ddof 0), min, max,
skewness and kurtosis (scipy.stats, bias=True, fisher=True; 0 for a constant window), waveform
length. View `full`: the wheel and IMU channels, on the windows whose fold_*_full >= 0 (runs with
all streams); view `required`: the wheel channels, on the windows whose fold_*_required >= 0.
RandomForestClassifier(n_estimators=trees, n_jobs=2, random_state=0) is trained per fold of
protocol (a) (fold_a_*) and (b) (fold_b_*); accuracy is pooled over all out-of-fold windows.
Prints protocol x view: sklearn plain-stats accuracy, Underfoot's accuracy and smoothed accuracy
(result.json) and the difference in points; writes --out.

Parity mode (--parity-out FILE). RandomForestClassifier(100 trees, n_jobs=2, random_state=0) and
GaussianNB() trained on the exported feature columns themselves (Underfoot's features), view full,
protocols (a) and (b), identical folds; the accuracies go to a JSON fixture that the C++ tests
compare their own forest and naive Bayes against (within 1.5 points). The forest is also fitted
with random_state 1..--parity-seeds-1 so the fixture records sklearn's own seed-to-seed spread
(the fixture's `accuracy` is random_state 0). Only parity is run unless --out is given as well.

Stream layout (file patterns, time column, channels, which stream is required) comes from the
recipe (--recipe, default recipes/borealtc.toml next to this script). Progress goes to stderr.
"""
import argparse
import csv
import datetime
import json
import pathlib
import sys
import time
import tomllib
import warnings

import numpy as np
import scipy
import scipy.stats
import sklearn
from sklearn.ensemble import RandomForestClassifier
from sklearn.naive_bayes import GaussianNB

from windows_csv import META_COLUMNS, ReadWindowsCsv  # tools/windows_csv.py, next to this script

ROOT = pathlib.Path(__file__).resolve().parent.parent
PLAIN_STATS = ("mean", "std", "min", "max", "skewness", "kurtosis", "wl")
VIEWS = ("full", "required")
PROTOCOLS = ("a", "b")
PARITY_TREES = 100


def Log(msg):
    print(msg, file=sys.stderr, flush=True)


def ReadWindows(path):
    try:
        return ReadWindowsCsv(path)
    except ValueError as e:
        raise SystemExit(f"error: {e}")


def Streams(recipe_path):
    with open(recipe_path, "rb") as f:
        doc = tomllib.load(f)
    return doc["streams"]


def ReadStream(path, stream):
    with open(path) as f:
        header = f.readline().rstrip("\r\n").split(",")
    cols = [stream["time_column"]] + list(stream["channels"])
    idx = [header.index(c) for c in cols]
    a = np.loadtxt(path, delimiter=",", skiprows=1, usecols=idx, ndmin=2)
    return a[:, 0], a[:, 1:]


def PlainStats(x):
    """(num_windows, n) -> (num_windows, 7): PLAIN_STATS of each row."""
    const = np.ptp(x, axis=1) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # constant windows: NaN, replaced below
        sk = scipy.stats.skew(x, axis=1, bias=True)
        ku = scipy.stats.kurtosis(x, axis=1, fisher=True, bias=True)
    mean = np.where(const, x[:, 0], x.mean(axis=1))
    std = np.where(const, 0.0, x.std(axis=1))
    sk = np.where(const | ~np.isfinite(sk), 0.0, sk)
    ku = np.where(const | ~np.isfinite(ku), 0.0, ku)
    wl = np.abs(np.diff(x, axis=1)).sum(axis=1)
    return np.stack([mean, std, x.min(axis=1), x.max(axis=1), sk, ku, wl], axis=1)


def BaselineFeatures(W, data, streams, eps):
    """Plain stats of every raw channel on native samples; NaN where a stream is missing."""
    names = [(s, c) for s, st in streams.items() for c in st["channels"]]
    cols = {}
    for j, (s, c) in enumerate(names):
        cols[(s, c)] = j
    F = np.full((len(W["run"]), len(names) * len(PLAIN_STATS)), np.nan)
    runs = {}
    for i, r in enumerate(W["run"]):
        runs.setdefault(r, []).append(i)
    short = 0
    for n, (run, rows) in enumerate(runs.items()):
        cls, rid = run.split("/", 1)
        rows = np.array(rows)
        for sname, st in streams.items():
            path = pathlib.Path(data) / cls / st["file"].replace("{run}", rid)
            if not path.is_file():
                continue
            t, x = ReadStream(path, st)
            lo = np.searchsorted(t, W["start_s"][rows] - eps, side="left")
            hi = np.searchsorted(t, W["end_s"][rows] + eps, side="right")
            cnt = hi - lo
            short += int(np.count_nonzero(cnt < 2))
            for c in np.unique(cnt):
                if c < 1:
                    continue
                sel = np.flatnonzero(cnt == c)
                gather = lo[sel][:, None] + np.arange(c)[None, :]
                for k, ch in enumerate(st["channels"]):
                    j = cols[(sname, ch)] * len(PLAIN_STATS)
                    F[rows[sel], j:j + len(PLAIN_STATS)] = PlainStats(x[gather, k])
        if (n + 1) % 10 == 0 or n + 1 == len(runs):
            Log(f"  plain stats: {n + 1}/{len(runs)} runs")
    if short:
        Log(f"warning: {short} (window, stream) pairs have fewer than 2 native samples")
    fnames = [f"{c}.{s}" for _, c in names for s in PLAIN_STATS]
    stream_of = [s for s, _ in names for _ in PLAIN_STATS]
    return F, fnames, stream_of


def CrossValidate(make, X, y, folds, what):
    m = folds >= 0
    pred = np.empty(len(y), dtype=object)
    per_fold = []
    for f in sorted(set(folds[m].tolist())):
        tr = m & (folds != f)
        te = m & (folds == f)
        model = make().fit(X[tr], y[tr])
        pred[te] = model.predict(X[te])
        per_fold.append(float(np.mean(pred[te] == y[te])))
        Log(f"  {what}: fold {f}: {np.count_nonzero(tr)} train, {np.count_nonzero(te)} test, "
            f"accuracy {per_fold[-1]:.4f}")
    return {"accuracy": float(np.mean(pred[m] == y[m])), "fold_accuracy": per_fold,
            "windows": int(np.count_nonzero(m)), "folds": len(per_fold)}


def Get(d, *path):
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def Parity(W, out, seeds):
    m = W["fold_a_full"] >= 0
    cols = [j for j in range(W["X"].shape[1]) if not np.any(np.isnan(W["X"][m, j]))]
    dropped = [W["features"][j] for j in range(W["X"].shape[1]) if j not in cols]
    if dropped:
        Log(f"warning: {len(dropped)} feature columns have empty cells in view full, "
            f"left out: {dropped[:5]}")
    X = W["X"][:, cols]
    y = W["label"]
    doc = {"generator": "tools/borealtc_sklearn_baseline.py --parity-out",
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "sklearn": sklearn.__version__, "numpy": np.__version__,
           "view": "full", "features": len(cols), "windows": int(np.count_nonzero(m)),
           "feature_names": [W["features"][j] for j in cols],
           "tolerance_points": 1.5,
           "models": {"random_forest": {"n_estimators": PARITY_TREES, "random_state": 0,
                                        "max_features": "sqrt", "n_jobs": 2},
                      "gaussian_nb": {"var_smoothing": 1e-9}},
           "protocols": {}}
    for p in PROTOCOLS:
        folds = W[f"fold_{p}_full"]
        t = time.perf_counter()
        rf = CrossValidate(lambda: RandomForestClassifier(
            n_estimators=PARITY_TREES, n_jobs=2, random_state=0), X, y, folds, f"parity RF ({p})")
        t_rf = time.perf_counter() - t
        spread = [rf["accuracy"]]
        for seed in range(1, seeds):  # seed-to-seed spread of sklearn's own forest
            spread.append(CrossValidate(lambda: RandomForestClassifier(
                n_estimators=PARITY_TREES, n_jobs=2, random_state=seed), X, y, folds,
                f"parity RF ({p}) random_state={seed}")["accuracy"])
        rf["random_state_accuracies"] = spread
        rf["random_state_mean"] = float(np.mean(spread))
        rf["random_state_std"] = float(np.std(spread))
        t = time.perf_counter()
        nb = CrossValidate(lambda: GaussianNB(), X, y, folds, f"parity NB ({p})")
        t_nb = time.perf_counter() - t
        doc["protocols"][p] = {"random_forest": rf, "gaussian_nb": nb,
                               "seconds": {"random_forest": t_rf, "gaussian_nb": t_nb}}
        print(f"parity view full protocol ({p}): RandomForest {rf['accuracy']:.4f} "
              f"(random_state 0..{seeds - 1}: mean {rf['random_state_mean']:.4f}, "
              f"std {100 * rf['random_state_std']:.2f} pts), GaussianNB {nb['accuracy']:.4f}")
    pathlib.Path(out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(out).write_text(json.dumps(doc, indent=1) + "\n")
    Log(f"wrote {out}")


def Baseline(args, W, streams):
    t = time.perf_counter()
    F, fnames, stream_of = BaselineFeatures(W, args.data, streams, args.time_eps)
    t_feat = time.perf_counter() - t
    Log(f"plain stats: {F.shape[0]} windows x {F.shape[1]} features in {t_feat:.2f} s")
    required = {s for s, st in streams.items() if st.get("required", False)}
    view_cols = {"full": np.arange(F.shape[1]),
                 "required": np.array([j for j, s in enumerate(stream_of) if s in required])}
    result = json.loads(pathlib.Path(args.result).read_text()) if args.result else None
    y = W["label"]
    table = {}
    t = time.perf_counter()
    for v in VIEWS:
        X = F[:, view_cols[v]]
        for p in PROTOCOLS:
            folds = W[f"fold_{p}_{v}"].copy()
            m = folds >= 0
            if not np.any(m):
                continue
            bad = m & np.any(np.isnan(X), axis=1)
            if np.any(bad):
                Log(f"warning: view {v}: {np.count_nonzero(bad)} windows lack a stream's "
                    f"samples, left out")
                folds[bad] = -1
            r = CrossValidate(lambda: RandomForestClassifier(
                n_estimators=args.trees, n_jobs=2, random_state=0), X, y, folds,
                f"view {v} protocol ({p})")
            r["underfoot_accuracy"] = Get(result, "views", v, "protocols", p, "accuracy")
            r["underfoot_smoothed_accuracy"] = Get(result, "views", v, "protocols", p,
                                                   "smoothed_accuracy")
            ua = r["underfoot_accuracy"]
            r["difference_points"] = (100.0 * (ua - r["accuracy"])
                                      if isinstance(ua, (int, float)) else None)
            table[(v, p)] = r
    t_cv = time.perf_counter() - t

    print(f"{'protocol':<10}{'view':<10}{'sklearn plain':>14}{'Underfoot':>11}{'smoothed':>10}"
          f"{'diff pts':>10}")
    for (v, p), r in sorted(table.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        ua, us, d = (r["underfoot_accuracy"], r["underfoot_smoothed_accuracy"],
                     r["difference_points"])
        print(f"({p}){'':<7}{v:<10}{r['accuracy']:>14.4f}"
              f"{(f'{ua:.4f}' if isinstance(ua, (int, float)) else '-'):>11}"
              f"{(f'{us:.4f}' if isinstance(us, (int, float)) else '-'):>10}"
              f"{(f'{d:+.1f}' if d is not None else '-'):>10}")
    print("(diff pts = Underfoot accuracy - sklearn plain-stats accuracy, in percentage points)")
    doc = {"generator": "tools/borealtc_sklearn_baseline.py",
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "windows_csv": str(args.windows), "result_json": args.result,
           "trees": args.trees, "n_jobs": 2, "random_state": 0,
           "plain_stats": list(PLAIN_STATS), "time_eps_s": args.time_eps,
           "features": {v: [fnames[j] for j in view_cols[v]] for v in VIEWS},
           "seconds": {"features": t_feat, "cv": t_cv},
           "versions": {"numpy": np.__version__, "scipy": scipy.__version__,
                        "sklearn": sklearn.__version__},
           "protocols": {p: {v: table[(v, p)] for v in VIEWS if (v, p) in table}
                         for p in PROTOCOLS}}
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    Log(f"wrote {args.out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="the dataset folder (class folders)")
    ap.add_argument("--windows", required=True, help="the CLI's --export-windows CSV")
    ap.add_argument("--result", help="the CLI's --json result (for the side-by-side table)")
    ap.add_argument("--trees", type=int, default=100)
    ap.add_argument("--out", help="baseline JSON (default baseline.json; with --parity-out the "
                    "baseline runs only if --out is given)")
    ap.add_argument("--parity-out", help="write the RF/NB parity fixture on Underfoot's features")
    ap.add_argument("--parity-seeds", type=int, default=5,
                    help="parity: also fit random_state 1..N-1 to record sklearn's own spread")
    ap.add_argument("--recipe", default=str(ROOT / "recipes" / "borealtc.toml"),
                    help="recipe naming the streams (file patterns, channels)")
    ap.add_argument("--time-eps", type=float, default=1e-6,
                    help="seconds added on both sides of [start_s, end_s] (CSV rounding)")
    args = ap.parse_args()
    streams = Streams(args.recipe)
    t = time.perf_counter()
    W = ReadWindows(args.windows)
    Log(f"read {len(W['run'])} windows x {len(W['features'])} features from {args.windows} in "
        f"{time.perf_counter() - t:.2f} s")
    if args.parity_out:
        Parity(W, args.parity_out, args.parity_seeds)
        if not args.out:
            return 0
    if not args.out:
        args.out = "baseline.json"
    Baseline(args, W, streams)
    return 0


if __name__ == "__main__":
    sys.exit(main())
