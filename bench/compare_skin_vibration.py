#!/usr/bin/python3
"""Skin-vibration benchmark (issue 6): Underfoot's SVM grid search, SVM predict, EM mixtures and tactile descriptors against scikit-learn / numpy.

Run with Debian's interpreter (it has numpy, scipy and scikit-learn), after a release build of
underfoot_skin_vibration_bench_driver:
    /usr/bin/python3 bench/compare_skin_vibration.py [--build-dir build/release] [--out bench/results/skin_vibration.json]
    /usr/bin/python3 bench/compare_skin_vibration.py --smoke --out /tmp/skin_vibration_smoke.json   # CI, < 30 s

One run, identical data on both sides: <driver> data (bench/skin_vibration_bench_driver.cpp) builds
the protocol's 150 sliding records (pipelines::BuildSkinDataset) and writes, as CSV (%.17g, read
back exactly), the texture study's training / test parts (70 % stratified split, seed 1) of the
mobility+correlation descriptor set, the repeated stratified fold assignments of the training
part, the set's columns of all 150 records z-scored, and (float64) the raw accelerometers of 20
records. Then:
  1. SVM grid search. Ours: eval::SvmGridSearch over the default 7 x 7 grid and the 10 x 10 folds,
     1 and 2 threads. Peer: GridSearchCV(Pipeline([StandardScaler(), SVC(kernel="rbf", tol=1e-3)]),
     cv=<the driver's folds as (train, test) lists>, refit=False), n_jobs 1 and 2. Every cell's mean
     and sd of the fold accuracies asserted equal to 1e-12, and the best index equal.
  2. Single-record predict. The SVM refit with probabilities on the training part at the chosen
     (C, gamma): ours SvmPredictor::PredictProba and Vote on one raw row (the model standardises
     inside); sklearn's Pipeline.predict_proba / predict on x.reshape(1, -1) (the same work), and
     the bare SVC on the pre-scaled row. The votes on the test part asserted equal to sklearn's
     predict (libsvm on both sides); Platt probabilities come from libsvm's internal 5-fold CV,
     whose shuffle differs between the two builds, so they are only compared (agreement rate).
  3. EM. FitGaussianMixture against GaussianMixture(n_components=2) on the z-scored descriptors,
     full and diagonal covariances: (a) from the same explicit start (the driver's k-means++ seeds
     give it; the script rebuilds it from the seeds and checks it; sklearn gets weights_init,
     means_init and precisions_init = its inverse), same tol / max_iter / reg_covar: lower bound
     asserted equal to 1e-8 relative, n_iter and labels equal; (b) each side's own k-means++
     starts, n_init=10: timed, both log-likelihoods reported.
  4. Descriptors. features::ComputeSkinDescriptors per record (14 cells x 3 axes x 250 samples)
     against a vectorised numpy implementation on the same raw records (one record per call, and
     all records in one call); asserted equal to 1e-10 relative.
Writes JSON (every figure, ratios = peer / ours, versions, machine, load average) and prints a
table.

Exit status 2 on bad input (driver missing or failing, files of the wrong shape), 1 when a check
fails.
"""
import argparse
import datetime
import math
import os
import pathlib
import sys
import time
import warnings

import numpy as np
import scipy
import sklearn
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from bench_common import AddSizeArgs, FinishRun, InputError, LatencyStats, Log, Machine, Ratio, ResolveRun, RunDriver, WorkDir  # bench/bench_common.py

try:
    from threadpoolctl import threadpool_limits
except ImportError:
    threadpool_limits = None

CV_TOLERANCE = 1e-12          # |mean (sd) CV accuracy ours - sklearn| per cell
LOWER_BOUND_RTOL = 1e-8       # EM lower bound, relative
START_RTOL = 1e-10            # the explicit start rebuilt from the seeds
DESCRIPTOR_RTOL = 1e-10       # descriptors, relative

FULL = {"folds": 10, "cv_repeats": 10, "grid_step": 1, "grid_repeats": 3, "peer_grid_repeats": 3,
        "latency_calls": 20000, "peer_latency_calls": 1000, "fit_repeats": 5, "gmm_repeats": 200,
        "gmm_repeats_ninit": 50, "peer_gmm_repeats": 20, "peer_gmm_repeats_ninit": 5, "raw_records": 20,
        "descriptor_repeats": 200, "peer_descriptor_repeats": 20}
SMOKE = {"folds": 5, "cv_repeats": 1, "grid_step": 3, "grid_repeats": 1, "peer_grid_repeats": 1,
         "latency_calls": 2000, "peer_latency_calls": 100, "fit_repeats": 1, "gmm_repeats": 20,
         "gmm_repeats_ninit": 5, "peer_gmm_repeats": 3, "peer_gmm_repeats_ninit": 1, "raw_records": 5,
         "descriptor_repeats": 20, "peer_descriptor_repeats": 5}


def Csv(path, min_cols=1):
    """A numeric CSV with a header: (column names, rows x columns float64)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError(f"{path}: missing")
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header) or data.shape[1] < min_cols or not np.all(np.isfinite(data)):
        raise InputError(f"{path}: {data.shape} values for {len(header)} columns, or a non-finite value")
    return header, data


def ReadLabelled(path):
    header, d = Csv(path, 3)
    if header[:2] != ["record", "label"]:
        raise InputError(f"{path}: expected columns record,label,f0,...")
    return d[:, 0].astype(int), d[:, 1].astype(int), np.ascontiguousarray(d[:, 2:])


def TimeCalls(fn, rows, calls):
    """Per-call latency of fn(row) cycling through rows (10 warm-up calls)."""
    for i in range(min(10, calls)):
        fn(rows[i % len(rows)])
    ns = []
    for i in range(calls):
        r = rows[i % len(rows)]
        t0 = time.perf_counter_ns()
        fn(r)
        ns.append(time.perf_counter_ns() - t0)
    return LatencyStats(ns)


def Repeat(fn, repeats):
    """fn() repeats times: (wall seconds, process CPU seconds, first result)."""
    wall, cpu, first = [], [], None
    for i in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        if i == 0:
            first = out
    return wall, cpu, first


def Timing(wall, cpu=None):
    t = {"wall_s": wall, "median_s": float(np.median(wall)), "min_s": float(np.min(wall))}
    if cpu is not None:
        t["cpu_s"] = cpu
        t["median_cpu_s"] = float(np.median(cpu))
    return t


def MaxRel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    den = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(den > 0, np.abs(a - b) / den, 0.0)
    return float(np.max(r)) if r.size else 0.0


# ---------------------------------------------------------------- 1. grid search
def GridPeer(x, y, assignments, c_values, gamma_values, n_jobs, repeats):
    cv = []
    for a in assignments.T:
        for f in range(int(a.max()) + 1):
            cv.append((np.flatnonzero(a != f), np.flatnonzero(a == f)))
    pipe = Pipeline([("scale", StandardScaler()), ("svc", SVC(kernel="rbf", tol=1e-3))])
    search = GridSearchCV(pipe, {"svc__C": list(c_values), "svc__gamma": list(gamma_values)}, cv=cv, n_jobs=n_jobs,
                          refit=False, scoring="accuracy", error_score="raise")
    if n_jobs > 1:
        # Start joblib's (reusable) worker processes outside the timing: one setting, untimed.
        GridSearchCV(pipe, {"svc__C": [c_values[0]], "svc__gamma": [gamma_values[0]]}, cv=cv, n_jobs=n_jobs,
                     refit=False).fit(x, y)
    wall, cpu, _ = Repeat(lambda: search.fit(x, y), repeats)
    params = search.cv_results_["params"]
    for k, p in enumerate(params):  # C-major, as ours (ParameterGrid sorts the keys: svc__C first)
        if p["svc__C"] != c_values[k // len(gamma_values)] or p["svc__gamma"] != gamma_values[k % len(gamma_values)]:
            raise InputError("GridSearchCV's parameter order is not C-major")
    return {"mean": search.cv_results_["mean_test_score"], "std": search.cv_results_["std_test_score"],
            "best": int(search.best_index_), "timing": Timing(wall, cpu), "splits": len(cv)}


# ---------------------------------------------------------------- 3. EM
def StartFromSeeds(z, seeds, cov_type, reg_covar):
    """The documented start: every row to its nearest seed (ties to the lower index), then the M step
    (sklearn's estimator formulas: N_k + 10 eps, reg_covar on the diagonal)."""
    d2 = ((z[:, None, :] - z[None, seeds, :]) ** 2).sum(axis=2)
    resp = np.zeros((z.shape[0], len(seeds)))
    resp[np.arange(z.shape[0]), np.argmin(d2, axis=1)] = 1.0
    nk = resp.sum(axis=0) + 10 * np.finfo(resp.dtype).eps
    means = resp.T @ z / nk[:, None]
    if cov_type == "full":
        cov = np.empty((len(seeds), z.shape[1], z.shape[1]))
        for k in range(len(seeds)):
            diff = z - means[k]
            cov[k] = (resp[:, k] * diff.T) @ diff / nk[k]
            cov[k].flat[:: z.shape[1] + 1] += reg_covar
    else:
        cov = np.stack([(resp[:, k:k + 1] * (z - means[k]) ** 2).sum(axis=0) / nk[k] + reg_covar for k in range(len(seeds))])
    return nk / z.shape[0], means, cov


def GmmPeer(z, case, cov_type, dg, repeats, repeats_ninit, seed):
    k, dim = dg["n_components"], z.shape[1]
    st = case["explicit_start"]["start"]
    w0 = np.asarray(st["weights"], dtype=float)
    m0 = np.asarray(st["means"], dtype=float).reshape(k, dim)
    if cov_type == "full":
        c0 = np.asarray(st["covariances"], dtype=float).reshape(k, dim, dim)
        p0 = np.stack([np.linalg.inv(c) for c in c0])
        p0 = 0.5 * (p0 + p0.transpose(0, 2, 1))
    else:
        c0 = np.asarray(st["covariances"], dtype=float).reshape(k, dim)
        p0 = 1.0 / c0
    rw, rm, rc = StartFromSeeds(z, case["explicit_start"]["seeds"], cov_type, dg["reg_covar"])
    start_diff = max(MaxRel(rw, w0), MaxRel(rm, m0), MaxRel(rc, c0))
    sk_type = "full" if cov_type == "full" else "diag"

    def Explicit():
        return GaussianMixture(n_components=k, covariance_type=sk_type, tol=dg["tol"], max_iter=dg["max_iter"],
                               reg_covar=dg["reg_covar"], weights_init=w0, means_init=m0, precisions_init=p0,
                               init_params="random_from_data", random_state=seed).fit(z)

    def Own():
        return GaussianMixture(n_components=k, covariance_type=sk_type, tol=dg["tol"], max_iter=dg["max_iter"],
                               reg_covar=dg["reg_covar"], n_init=case["own_init"]["n_init"], init_params="k-means++",
                               random_state=seed).fit(z)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        wall, cpu, gm = Repeat(Explicit, repeats)
        wall_n, cpu_n, gn = Repeat(Own, repeats_ninit)
    return {
        "explicit_start": {"estimator": f"GaussianMixture(covariance_type={sk_type!r}, weights_init, means_init, "
                                        "precisions_init = inverse of the driver's start, init_params='random_from_data' "
                                        "(overridden by the three inits; cheaper than the default k-means)",
                           "lower_bound": float(gm.lower_bound_), "n_iter": int(gm.n_iter_),
                           "converged": bool(gm.converged_), "score": float(gm.score(z)), "labels": gm.predict(z),
                           "timing": Timing(wall, cpu), "repeats": repeats,
                           "start_rebuilt_from_seeds_max_rel_diff": start_diff},
        "own_init": {"estimator": f"GaussianMixture(covariance_type={sk_type!r}, n_init={case['own_init']['n_init']}, "
                                  f"init_params='k-means++', random_state={seed})",
                     "lower_bound": float(gn.lower_bound_), "n_iter": int(gn.n_iter_),
                     "converged": bool(gn.converged_), "score": float(gn.score(z)), "labels": gn.predict(z),
                     "timing": Timing(wall_n, cpu_n), "repeats": repeats_ninit},
    }


# ---------------------------------------------------------------- 4. descriptors
PAIRS_A, PAIRS_B = [0, 0, 1], [1, 2, 2]


def SkinDescriptorsNumpy(acc, arms=2, cells_per_arm=7):
    """acc (..., cells * 3, n), channel = cell * 3 + axis, cells arm-major -> (..., 24): per arm the
    cell means of Hjorth activity, mobility, complexity per axis and the axis-pair correlations,
    part-major [A | M | C | Corr], each [arm 0 (3), arm 1 (3)]. Population variances; a ratio
    dividing by a zero variance, and every value of a constant channel, is 0; correlations clipped
    to [-1, 1]."""
    lead, n = acc.shape[:-2], acc.shape[-1]
    x = acc.reshape(lead + (arms, cells_per_arm, 3, n))
    const = x.max(axis=-1) == x.min(axis=-1)
    dx = np.diff(x, axis=-1)
    ddx = np.diff(dx, axis=-1)
    v0 = np.where(const, 0.0, x.var(axis=-1))
    v1 = np.where(const, 0.0, dx.var(axis=-1))
    v2 = np.where(const, 0.0, ddx.var(axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        mob = np.where(v0 > 0, np.sqrt(v1 / v0), 0.0)
        mob_dx = np.where(v1 > 0, np.sqrt(v2 / v1), 0.0)
        comp = np.where(mob > 0, mob_dx / mob, 0.0)
        xc = x - x.mean(axis=-1, keepdims=True)
        ss = np.einsum("...t,...t->...", xc, xc)
        cross = np.einsum("...t,...t->...", xc[..., PAIRS_A, :], xc[..., PAIRS_B, :])
        den = np.sqrt(ss[..., PAIRS_A] * ss[..., PAIRS_B])
        ok = (den > 0) & ~const[..., PAIRS_A] & ~const[..., PAIRS_B]
        corr = np.where(ok, np.clip(cross / den, -1.0, 1.0), 0.0)
    parts = [p.mean(axis=-2).reshape(lead + (arms * 3,)) for p in (v0, mob, comp, corr)]
    return np.concatenate(parts, axis=-1)


# ---------------------------------------------------------------- report
def PrintTable(res):
    d, r = res["data"], res["ratios"]
    g, p, m, ds = res["grid_search"], res["predict"], res["em"], res["descriptors"]
    print(f"skin vibration: {d['records']} sliding records, {d['set']} ({d['dim']} values); SVM on {d['train_rows']} "
          f"training / {d['test_rows']} test records; grid {g['settings']} settings x {g['splits']} folds = "
          f"{g['fits']} fits{' (SMOKE)' if res['smoke'] else ''}")
    rows = [("", "Underfoot", "peer", "ratio")]
    for t in ("1", "2"):
        if t in g["underfoot"]["timing"] and t in g["sklearn"]:
            rows.append((f"grid search, {t} thread(s) / n_jobs={t}, s", f"{g['underfoot']['timing'][t]['median_s']:.3f}",
                         f"{g['sklearn'][t]['timing']['median_s']:.2f}", f"{r[f'grid_search_{t}']['value']:.1f}x"))
    rows.append(("SVM refit with probabilities, s", f"{p['underfoot']['median_fit_s']:.4f}",
                 f"{p['sklearn']['median_fit_s']:.4f}", f"{r['svm_fit_probability']['value']:.1f}x"))
    for key, label in (("predict_proba", "1-record predict_proba, us (Pipeline)"), ("vote", "1-record vote / predict, us (Pipeline)")):
        rows.append((label, f"{p['underfoot'][key]['median_us']:.2f}", f"{p['sklearn']['pipeline_' + key]['median_us']:.1f}",
                     f"{r['predict_' + key + '_pipeline']['value']:.0f}x"))
        rows.append(("  ... sklearn bare SVC on the pre-scaled row", "", f"{p['sklearn']['svc_' + key]['median_us']:.1f}",
                     f"{r['predict_' + key + '_svc']['value']:.0f}x"))
    for cov in ("full", "diag"):
        e = m[cov]
        rows.append((f"EM {cov}, explicit start ({e['underfoot']['explicit_start']['n_iter']} iterations), ms",
                     f"{1e3 * e['underfoot']['explicit_start']['median_fit_s']:.3f}",
                     f"{1e3 * e['sklearn']['explicit_start']['timing']['median_s']:.2f}",
                     f"{r[f'em_{cov}_explicit']['value']:.0f}x"))
        rows.append((f"EM {cov}, own k-means++ x {e['underfoot']['own_init']['n_init']}, ms",
                     f"{1e3 * e['underfoot']['own_init']['median_fit_s']:.3f}",
                     f"{1e3 * e['sklearn']['own_init']['timing']['median_s']:.2f}",
                     f"{r[f'em_{cov}_own_init']['value']:.0f}x"))
    rows.append(("descriptors per record (numpy, one record per call), us", f"{ds['underfoot']['best_us_per_record']:.1f}",
                 f"{ds['numpy_per_record']['best_us_per_record']:.1f}", f"{r['descriptors_per_record']['value']:.1f}x"))
    rows.append(("descriptors per record (numpy, all records in one call), us", "",
                 f"{ds['numpy_batch']['best_us_per_record']:.1f}", f"{r['descriptors_batch']['value']:.1f}x"))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    for row in rows:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    print(f"grid: max |mean CV accuracy diff| {g['max_abs_mean_diff']:.1e}, sd {g['max_abs_std_diff']:.1e}, best "
          f"{g['underfoot']['best']} / {g['sklearn_best']} (C={g['chosen']['C']:g}, gamma={g['chosen']['gamma']:g}, "
          f"CV {100 * g['chosen']['mean']:.2f} %); votes = sklearn predict on {p['vote_agreement']:.0%} of the test part; "
          f"probability argmax agreement {p['proba_label_agreement']:.0%}, max |p diff| {p['max_abs_proba_diff']:.3f}")
    for cov in ("full", "diag"):
        e = m[cov]
        print(f"EM {cov}: explicit start lower bound {e['underfoot']['explicit_start']['lower_bound']:.10f} / "
              f"{e['sklearn']['explicit_start']['lower_bound']:.10f} (rel {e['explicit_lower_bound_rel_diff']:.1e}); own starts "
              f"{e['underfoot']['own_init']['lower_bound']:.6f} / {e['sklearn']['own_init']['lower_bound']:.6f}, label "
              f"agreement {e['own_init_label_agreement']:.0%}")
    print(f"descriptors: max relative diff {ds['max_rel_diff_per_record']:.1e} (per record) / {ds['max_rel_diff_batch']:.1e} (batch)")


# ---------------------------------------------------------------- main
def Main():
    root = pathlib.Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build-dir", default=str(root / "build" / "release"))
    AddSizeArgs(p, FULL, SMOKE)
    p.add_argument("--set", default="mobility+correlation", help="descriptor set of the SVM and the mixtures")
    p.add_argument("--seed", type=int, default=1, help="split, folds, SVM Platt CV and mixture seeds (both sides)")
    p.add_argument("--threads", type=int, default=2, help="dataset simulation threads")
    p.add_argument("--keep-data", help="write the driver's files to this directory (kept) instead of a temporary one")
    p.add_argument("--out", help="default bench/results/skin_vibration.json (--smoke: a temporary file)")
    args = p.parse_args()
    driver = ResolveRun(args, FULL, SMOKE, "skin_vibration", root)
    if driver is None:
        return 2
    t_start = time.perf_counter()
    load_start = os.getloadavg()
    problems, notes = [], []
    tmp_ctx, work = WorkDir(args.keep_data, "skin_vibration")
    blas = threadpool_limits(1) if threadpool_limits else None  # the peer's BLAS on one thread (ours: none)
    try:
        Log("Underfoot: data")
        ddata = RunDriver(driver, ["data", "--out-dir", work, "--set", args.set, "--seed", args.seed,
                                   "--train-fraction", 0.7, "--folds", args.folds, "--cv-repeats", args.cv_repeats,
                                   "--fold-seed", args.seed, "--raw-records", args.raw_records, "--threads", args.threads])
        if not ddata["raw"]["descriptors_equal_dataset"]:
            problems.append("data: the raw records simulated again do not give the dataset's descriptors bit for bit")

        # ---- 1. grid search
        rec_tr, y_tr, x_tr = ReadLabelled(work / "svm_train.csv")
        rec_te, y_te, x_te = ReadLabelled(work / "svm_test.csv")
        _, folds = Csv(work / "folds.csv")
        folds = folds.astype(int)
        if x_tr.shape != (ddata["train_rows"], ddata["dim"]) or x_te.shape != (ddata["test_rows"], ddata["dim"]) \
                or folds.shape != (ddata["train_rows"], args.cv_repeats):
            raise InputError("svm_train.csv / svm_test.csv / folds.csv: shapes differ from the driver's report")
        if set(rec_tr) & set(rec_te):
            problems.append("split: a record is in both the training and the test part")
        c_all, g_all = ddata["default_grid"]["C"], ddata["default_grid"]["gamma"]
        c_values, g_values = c_all[::args.grid_step], g_all[::args.grid_step]
        Log(f"Underfoot: grid search {len(c_values)} x {len(g_values)} settings, {args.folds} folds x {args.cv_repeats}, "
            f"threads 1 and 2, {args.grid_repeats} run(s) each")
        dgrid = RunDriver(driver, ["grid", "--train", work / "svm_train.csv", "--folds", work / "folds.csv",
                                   "--C", ",".join(repr(float(c)) for c in c_values),
                                   "--gamma", ",".join(repr(float(g)) for g in g_values),
                                   "--threads", "1,2", "--repeats", args.grid_repeats])
        if not dgrid["identical_across_runs"]:
            problems.append("grid: SvmGridSearch gave different cells or best index across runs / thread counts")
        sk_grid = {}
        for jobs in (1, 2):
            Log(f"sklearn: GridSearchCV n_jobs={jobs}, {args.peer_grid_repeats} run(s)")
            sk_grid[str(jobs)] = GridPeer(x_tr, y_tr, folds, c_values, g_values, jobs, args.peer_grid_repeats)
        ours_mean = np.array([c["mean"] for c in dgrid["cells"]])
        ours_std = np.array([c["std"] for c in dgrid["cells"]])
        sk = sk_grid["1"]
        d_mean = float(np.max(np.abs(ours_mean - sk["mean"])))
        d_std = float(np.max(np.abs(ours_std - sk["std"])))
        if not d_mean <= CV_TOLERANCE:
            problems.append(f"grid: max |mean CV accuracy ours - sklearn| = {d_mean:.3e} > {CV_TOLERANCE:g} "
                            f"(cells {np.flatnonzero(np.abs(ours_mean - sk['mean']) > CV_TOLERANCE).tolist()})")
        if not d_std <= CV_TOLERANCE:
            problems.append(f"grid: max |sd of fold accuracies ours - sklearn| = {d_std:.3e} > {CV_TOLERANCE:g}")
        if not (np.array_equal(sk_grid["1"]["mean"], sk_grid["2"]["mean"]) and sk_grid["1"]["best"] == sk_grid["2"]["best"]):
            problems.append("grid: sklearn n_jobs=1 and n_jobs=2 differ")
        best_tie = None
        if dgrid["best"] != sk["best"]:
            a, b = dgrid["best"], sk["best"]
            # A different best index is only acceptable at a tie to rounding of the summed fold accuracies.
            if abs(ours_mean[a] - ours_mean[b]) <= CV_TOLERANCE and abs(sk["mean"][a] - sk["mean"][b]) <= CV_TOLERANCE:
                best_tie = f"cells {a} and {b} tie to {CV_TOLERANCE:g} (mean {ours_mean[a]!r} / {ours_mean[b]!r} ours, " \
                           f"{sk['mean'][a]!r} / {sk['mean'][b]!r} sklearn): the summation order broke the tie"
                notes.append("grid: best index differs at a tie: " + best_tie)
            problems.append(f"grid: best index ours {a} != sklearn {b}" + (f" ({best_tie})" if best_tie else ""))
        chosen = dgrid["cells"][dgrid["best"]]
        grid = {
            "settings": dgrid["settings"], "splits": dgrid["splits"], "fits": dgrid["fits"], "C": c_values, "gamma": g_values,
            "underfoot": {"timing": dgrid["timing"], "best": dgrid["best"], "cells": dgrid["cells"], "call": dgrid["call"],
                          "runs_per_thread_count": dgrid["repeats"]},
            "sklearn": {j: {"timing": v["timing"], "best": v["best"]} for j, v in sk_grid.items()},
            "sklearn_estimator": "GridSearchCV(Pipeline([StandardScaler(), SVC(kernel='rbf', tol=1e-3)]), cv=<driver's "
                                 "folds>, scoring='accuracy', refit=False, n_jobs=1 / 2); n_jobs=2: joblib's worker "
                                 "processes started by an untimed one-setting search first",
            "sklearn_mean": sk["mean"].tolist(), "sklearn_std": sk["std"].tolist(), "sklearn_best": sk["best"],
            "max_abs_mean_diff": d_mean, "max_abs_std_diff": d_std, "tolerance": CV_TOLERANCE, "best_tie": best_tie,
            "chosen": chosen,
        }

        # ---- 2. predict
        Log(f"Underfoot: SVM refit with probabilities (C={chosen['C']:g}, gamma={chosen['gamma']:g}), latency")
        dpred = RunDriver(driver, ["predict", "--train", work / "svm_train.csv", "--test", work / "svm_test.csv",
                                   "--C", repr(float(chosen["C"])), "--gamma", repr(float(chosen["gamma"])),
                                   "--seed", args.seed, "--calls", args.latency_calls, "--fit-repeats", args.fit_repeats,
                                   "--out", work / "predict_cpp.csv"])
        _, pc = Csv(work / "predict_cpp.csv", 3)
        ours_vote, ours_plabel, ours_p = pc[:, 0].astype(int), pc[:, 1].astype(int), pc[:, 2:]
        if pc.shape[0] != len(y_te):
            raise InputError("predict_cpp.csv: one row per test record expected")

        def MakeSvm():
            return Pipeline([("scale", StandardScaler()),
                             ("svc", SVC(kernel="rbf", C=chosen["C"], gamma=chosen["gamma"], tol=1e-3, probability=True,
                                         random_state=args.seed))]).fit(x_tr, y_tr)

        Log("sklearn: SVC refit with probabilities, latency")
        fit_wall, fit_cpu, pipe = Repeat(MakeSvm, args.fit_repeats)
        sk_vote = pipe.predict(x_te)
        sk_p = np.zeros_like(ours_p)
        sk_p[:, pipe.classes_] = pipe.predict_proba(x_te)
        sk_plabel = np.argmax(sk_p, axis=1)
        vote_agree = float(np.mean(ours_vote == sk_vote))
        if vote_agree != 1.0:
            problems.append(f"predict: our votes differ from sklearn's predict on {int(np.sum(ours_vote != sk_vote))} of "
                            f"{len(y_te)} test records (rows {np.flatnonzero(ours_vote != sk_vote).tolist()})")
        svc = pipe.named_steps["svc"]
        n_sv_sk = svc.n_support_.tolist()
        if n_sv_sk != dpred["n_sv"]:
            notes.append(f"predict: support vectors per class differ: ours {dpred['n_sv']}, sklearn {n_sv_sk}")
        z_te = pipe.named_steps["scale"].transform(x_te)
        raw_rows = [x_te[i].reshape(1, -1) for i in range(len(x_te))]
        z_rows = [z_te[i].reshape(1, -1) for i in range(len(z_te))]
        calls = args.peer_latency_calls
        sk_lat = {"pipeline_predict_proba": TimeCalls(pipe.predict_proba, raw_rows, calls),
                  "pipeline_vote": TimeCalls(pipe.predict, raw_rows, calls),
                  "svc_predict_proba": TimeCalls(svc.predict_proba, z_rows, calls),
                  "svc_vote": TimeCalls(svc.predict, z_rows, calls)}
        predict = {
            "C": chosen["C"], "gamma": chosen["gamma"], "test_rows": len(y_te),
            "underfoot": {"median_fit_s": dpred["median_fit_s"], "fit_s": dpred["fit_s"], "n_sv": dpred["n_sv"],
                          "predict_proba": dpred["predict_proba"], "vote": dpred["vote"],
                          "clock_overhead_ns": dpred["clock_overhead_ns"], "calls_made": dpred["calls_made"],
                          "test_accuracy_proba": float(np.mean(ours_plabel == y_te)),
                          "test_accuracy_vote": float(np.mean(ours_vote == y_te)),
                          "vote_vs_proba_disagreements": int(np.sum(ours_vote != ours_plabel))},
            "sklearn": dict(sk_lat, median_fit_s=float(np.median(fit_wall)), fit_s=fit_wall, n_sv=n_sv_sk,
                            estimator=f"Pipeline([StandardScaler(), SVC(C={chosen['C']:g}, gamma={chosen['gamma']:g}, "
                                      f"probability=True, random_state={args.seed})])",
                            calls_made={"pipeline_*": "Pipeline.predict_proba / predict(x.reshape(1, -1)), raw row",
                                        "svc_*": "SVC.predict_proba / predict(z.reshape(1, -1)), row pre-scaled by the "
                                                 "pipeline's StandardScaler outside the timing"},
                            test_accuracy_proba=float(np.mean(sk_plabel == y_te)),
                            test_accuracy_vote=float(np.mean(sk_vote == y_te)),
                            vote_vs_proba_disagreements=int(np.sum(sk_vote != sk_plabel))),
            "vote_agreement": vote_agree,
            "proba_label_agreement": float(np.mean(ours_plabel == sk_plabel)),
            "max_abs_proba_diff": float(np.max(np.abs(ours_p - sk_p))),
            "mean_abs_proba_diff": float(np.mean(np.abs(ours_p - sk_p))),
            "note": "Platt sigmoids are fitted on libsvm's internal 5-fold CV, shuffled by the C library's rand() "
                    "(ours, srand(seed)) and by sklearn's own seeded generator: the probabilities differ, the votes not",
        }

        # ---- 3. EM
        Log("Underfoot: EM (full, diagonal; explicit start, own k-means++ starts)")
        dgmm = RunDriver(driver, ["gmm", "--data", work / "gmm_data.csv", "--seed", args.seed, "--tol", 1e-3,
                                  "--max-iter", 100, "--reg-covar", 1e-6, "--n-init", 10, "--repeats", args.gmm_repeats,
                                  "--repeats-ninit", args.gmm_repeats_ninit, "--out", work / "gmm_labels_cpp.csv"])
        _, gd = Csv(work / "gmm_data.csv", 4)
        z = np.ascontiguousarray(gd[:, 3:])
        lab_header, lab = Csv(work / "gmm_labels_cpp.csv")
        lab = {h: lab[:, i].astype(int) for i, h in enumerate(lab_header)}
        if z.shape != (ddata["records"], ddata["dim"]):
            raise InputError("gmm_data.csv: shape differs from the driver's report")
        zs = z.mean(axis=0), z.std(axis=0)
        if not (np.max(np.abs(zs[0])) < 1e-12 and np.max(np.abs(zs[1] - 1.0)) < 1e-12):
            problems.append("EM: the driver's data are not z-scored")
        em = {}
        for cov in ("full", "diag"):
            Log(f"sklearn: GaussianMixture {cov}")
            case = dgmm["cases"][cov]
            peer = GmmPeer(z, case, cov, dgmm, args.peer_gmm_repeats, args.peer_gmm_repeats_ninit, args.seed)
            ue, pe = case["explicit_start"], peer["explicit_start"]
            rel = abs(ue["lower_bound"] - pe["lower_bound"]) / abs(pe["lower_bound"])
            if not pe["start_rebuilt_from_seeds_max_rel_diff"] <= START_RTOL:
                problems.append(f"EM {cov}: the driver's start differs from the one rebuilt from its seeds by "
                                f"{pe['start_rebuilt_from_seeds_max_rel_diff']:.2e} relative")
            if not rel <= LOWER_BOUND_RTOL:
                problems.append(f"EM {cov}: lower bound ours {ue['lower_bound']!r} sklearn {pe['lower_bound']!r} "
                                f"(rel {rel:.2e} > {LOWER_BOUND_RTOL:g})")
            if ue["n_iter"] != pe["n_iter"]:
                problems.append(f"EM {cov}: n_iter ours {ue['n_iter']} sklearn {pe['n_iter']}")
            if ue["converged"] != pe["converged"]:
                problems.append(f"EM {cov}: converged ours {ue['converged']} sklearn {pe['converged']}")
            lab_diff = int(np.sum(lab[cov + "_explicit"] != pe["labels"]))
            if lab_diff:
                problems.append(f"EM {cov}: {lab_diff} labels differ from the same start")
            own_agree = float(np.mean(lab[cov + "_own"] == peer["own_init"]["labels"]))
            own_agree = max(own_agree, 1.0 - own_agree)  # 2 components: up to swapping them
            for part in ("explicit_start", "own_init"):
                peer[part]["labels"] = peer[part]["labels"].tolist()
            em[cov] = {"underfoot": case, "sklearn": peer, "explicit_lower_bound_rel_diff": rel,
                       "explicit_label_mismatches": lab_diff, "own_init_label_agreement": own_agree,
                       "own_init_lower_bound_diff": case["own_init"]["lower_bound"] - peer["own_init"]["lower_bound"]}

        # ---- 4. descriptors
        n_raw, samples = len(ddata["raw"]["records"]), ddata["raw"]["samples"]
        channels = ddata["raw"]["cells"] * ddata["raw"]["axes"]
        Log(f"Underfoot: descriptors of {n_raw} raw records")
        ddesc = RunDriver(driver, ["descriptors", "--raw", work / "raw_records.bin", "--records", n_raw, "--samples", samples,
                                   "--repeats", args.descriptor_repeats, "--out", work / "descriptors_cpp.csv"])
        raw = np.fromfile(work / "raw_records.bin", dtype=np.float64)
        if raw.size != n_raw * channels * samples:
            raise InputError(f"raw_records.bin: {raw.size} doubles, expected {n_raw} x {channels} x {samples}")
        raw = raw.reshape(n_raw, channels, samples)
        _, desc_cpp = Csv(work / "descriptors_cpp.csv")
        _, sliding = Csv(work / "sliding.csv", 5)
        desc_dataset = sliding[ddata["raw"]["records"], 4:]
        Log(f"numpy: descriptors, one record per call and all {n_raw} at once")
        reps = args.peer_descriptor_repeats
        best = [math.inf] * n_raw
        passes = []
        per_rec = [None] * n_raw
        for _ in range(reps):
            total = 0.0
            for i in range(n_raw):
                t0 = time.perf_counter()
                per_rec[i] = SkinDescriptorsNumpy(raw[i])
                dt = time.perf_counter() - t0
                best[i] = min(best[i], dt)
                total += dt
            passes.append(total / n_raw)
        per_rec = np.stack(per_rec)
        b_wall, _, batch = Repeat(lambda: SkinDescriptorsNumpy(raw), max(reps, 5))
        d_rec, d_batch = MaxRel(per_rec, desc_cpp), MaxRel(batch, desc_cpp)
        d_dataset = MaxRel(desc_cpp, desc_dataset)
        for what, dv in (("one record per call", d_rec), ("batch", d_batch)):
            if not dv <= DESCRIPTOR_RTOL:
                problems.append(f"descriptors ({what}): max relative |numpy - C++| = {dv:.3e} > {DESCRIPTOR_RTOL:g}")
        if d_dataset != 0.0:
            problems.append(f"descriptors: the driver's values differ from the dataset's (sliding.csv) by {d_dataset:.2e}")
        descriptors = {
            "records": n_raw, "channels": channels, "samples": samples, "record_indices": ddata["raw"]["records"],
            "underfoot": ddesc,
            "numpy_per_record": {"best_us_per_record": sum(best) / n_raw * 1e6, "median_us_per_record": float(np.median(passes)) * 1e6,
                                 "passes": reps, "how": "SkinDescriptorsNumpy(raw[i]) on one (42, 250) record: np.var of "
                                                       "x, diff, diff2; einsum correlations; cell means"},
            "numpy_batch": {"best_us_per_record": float(np.min(b_wall)) / n_raw * 1e6,
                            "median_us_per_record": float(np.median(b_wall)) / n_raw * 1e6, "passes": len(b_wall),
                            "how": f"the same function on all ({n_raw}, 42, 250) at once"},
            "timing": "per record: each record timed on its own in every pass, best = sum of per-record minima / records "
                      "(both sides); median over whole passes",
            "max_rel_diff_per_record": d_rec, "max_rel_diff_batch": d_batch, "max_rel_diff_vs_dataset": d_dataset,
            "tolerance": DESCRIPTOR_RTOL,
        }
    except InputError as e:
        Log(f"error: {e}")
        return 2
    finally:
        if blas is not None:
            blas.unregister()
        if not args.keep_data:
            tmp_ctx.cleanup()
    load_end = os.getloadavg()

    ratios = {}
    for t in ("1", "2"):
        ratios[f"grid_search_{t}"] = Ratio(grid["sklearn"][t]["timing"]["median_s"], grid["underfoot"]["timing"][t]["median_s"],
                                           f"GridSearchCV n_jobs={t} s / SvmGridSearch {t} thread(s) s (medians)")
    ratios["svm_fit_probability"] = Ratio(predict["sklearn"]["median_fit_s"], predict["underfoot"]["median_fit_s"],
                                          "Pipeline(StandardScaler, SVC(probability=True)).fit s / TrainSvm(probability) s")
    for key in ("predict_proba", "vote"):
        ours = predict["underfoot"][key]["median_us"]
        ratios[f"predict_{key}_pipeline"] = Ratio(predict["sklearn"]["pipeline_" + key]["median_us"], ours,
                                                  f"sklearn Pipeline {key} median us (raw row) / ours median us (raw row)")
        ratios[f"predict_{key}_svc"] = Ratio(predict["sklearn"]["svc_" + key]["median_us"], ours,
                                             f"sklearn bare SVC {key} median us (pre-scaled row) / ours median us (raw row)")
    for cov in ("full", "diag"):
        e = em[cov]
        ratios[f"em_{cov}_explicit"] = Ratio(e["sklearn"]["explicit_start"]["timing"]["median_s"],
                                             e["underfoot"]["explicit_start"]["median_fit_s"],
                                             f"GaussianMixture.fit s / FitGaussianMixture s, {cov}, the same explicit start")
        ratios[f"em_{cov}_own_init"] = Ratio(e["sklearn"]["own_init"]["timing"]["median_s"], e["underfoot"]["own_init"]["median_fit_s"],
                                             f"GaussianMixture(n_init=10, k-means++).fit s / FitGaussianMixture(n_init=10) s, {cov}")
    ratios["descriptors_per_record"] = Ratio(descriptors["numpy_per_record"]["best_us_per_record"],
                                             descriptors["underfoot"]["best_us_per_record"],
                                             "numpy us/record (one record per call) / ComputeSkinDescriptors us/record")
    ratios["descriptors_batch"] = Ratio(descriptors["numpy_batch"]["best_us_per_record"], descriptors["underfoot"]["best_us_per_record"],
                                        "numpy us/record (all records in one call) / ComputeSkinDescriptors us/record")
    result = {
        "generated_by": "bench/compare_skin_vibration.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": [pathlib.Path(sys.argv[0]).name] + sys.argv[1:],
        "smoke": args.smoke,
        "params": {k: getattr(args, k) for k in FULL} | {"set": args.set, "seed": args.seed, "threads": args.threads},
        "machine": dict(Machine(scipy=scipy.__version__, sklearn=sklearn.__version__), compiler=ddata.get("compiler"), loadavg_start=list(load_start), loadavg_end=list(load_end),
                        peer_blas_threads="1 (threadpoolctl)" if threadpool_limits else "default"),
        "data": {k: v for k, v in ddata.items() if k not in ("standardiser",)},
        "grid_search": grid, "predict": predict, "em": em, "descriptors": descriptors, "ratios": ratios,
        "checks": {"cv_tolerance": CV_TOLERANCE, "lower_bound_rtol": LOWER_BOUND_RTOL, "start_rtol": START_RTOL,
                   "descriptor_rtol": DESCRIPTOR_RTOL},
        "notes": notes, "problems": problems, "wall_s": time.perf_counter() - t_start,
    }
    return FinishRun(result, args.out, PrintTable, load_start, load_end)

if __name__ == "__main__":
    sys.exit(Main())
