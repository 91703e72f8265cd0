#!/usr/bin/python3
"""Wheel-energy benchmark (issue 5): Underfoot's front end, membership classifier and detectors against numpy / scikit-learn / xgboost.

Run with Debian's interpreter (it has numpy, scipy, scikit-learn and xgboost), after a release build
of underfoot_wheel_energy_bench_driver:
    /usr/bin/python3 bench/compare_wheel_energy.py [--build-dir build/release] [--out bench/results/wheel_energy.json]
    /usr/bin/python3 bench/compare_wheel_energy.py --smoke --out /tmp/wheel_energy_smoke.json   # CI, < 30 s

One run, identical data on both sides:
  1. <driver> data (bench/wheel_energy_bench_driver.cpp) simulates sweeps (sim::OmniWheelSimulator,
     the default front end), writes the raw frames of one sweep and its own K_e per frame, the
     surface database of the four known surfaces and the membership memory of every moving frame,
     and the detector training / test sets (CSV), and times the front end (ns/frame) and the
     membership step (ns/step);
  2. the numpy peer reads the same frames and runs the same front end (three motor Kalman filters,
     Joseph form, the reset rule, friction-compensated K_e, alpha): a per-sample loop with one 3x3
     filter per motor, and the same loop vectorised over the 3 motors (stacked matrices); the
     model is discretised on the peer's side (scipy.linalg.expm of the Van Loan block matrix); K_e
     must equal the driver's (max abs difference asserted <= 1e-9);
  3. the membership classifier (Gaussian membership + floor, EMA memory, argmax) in numpy on the
     driver's K_e: a per-sample loop and a batch form (all memberships at once, the memory by
     scipy.signal.lfilter per leg); memories and labels asserted equal to the driver's;
  4. <driver> detectors fits each detector model on detector_train.csv (median of --repeats fits),
     scores detector_test.csv and times single-window PredictProba; the peer fits scikit-learn's
     MLPClassifier / LogisticRegression / DecisionTreeClassifier / RandomForestClassifier and
     xgboost.train with the same parameters on the same CSV (StandardScaler in front where ours
     standardises), same accuracy and single-window predict_proba latency. A model the driver
     lacks is skipped with a note.
Writes JSON (every figure, ratios = peer / ours, machine) and prints a table.

Exit status 2 on bad input (driver missing or failing), 1 when a check fails (K_e or membership
differ, the driver and the peer saw different data).
"""
import argparse
import csv
import datetime
import json
import math
import os
import pathlib
import sys
import time
import warnings

import numpy as np
import scipy
import scipy.linalg
import scipy.signal
import sklearn
from sklearn.ensemble import RandomForestClassifier
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier

from bench_common import AddSizeArgs, FinishRun, InputError, LatencyStats, Log, Machine, Ratio, ResolveRun, RunDriver, WorkDir  # bench/bench_common.py

try:
    import xgboost
except ImportError:  # the xgboost row is then skipped
    xgboost = None
try:
    from threadpoolctl import threadpool_limits
except ImportError:
    threadpool_limits = None

KE_TOLERANCE = 1e-9          # max |K_e(numpy) - K_e(C++)|
MEMBERSHIP_TOLERANCE = 1e-9  # max |m(numpy) - m(C++)|
MODELS = ("mlp", "logistic_regression", "decision_tree", "decision_tree_exact", "random_forest", "xgboost")

FULL = {"model_trials": "0,1,2", "detector_trials": "3,4", "test_trials": "5,6", "windows_per_class": 500,
        "test_windows_per_class": 300, "unknown_windows_per_model": 150, "frames_legs": 216, "repeats": 3,
        "cpp_repeats": 20, "mlp_epochs": 200, "trees": 100, "xgb_rounds": 100, "latency_calls": 20000,
        "peer_latency_calls": 200}
SMOKE = {"model_trials": "0", "detector_trials": "1", "test_trials": "2", "windows_per_class": 50,
         "test_windows_per_class": 30, "unknown_windows_per_model": 15, "frames_legs": 6, "repeats": 1,
         "cpp_repeats": 3, "mlp_epochs": 10, "trees": 10, "xgb_rounds": 10, "latency_calls": 1000,
         "peer_latency_calls": 20}


def BestOf(fn, repeats):
    """Runs fn() repeats times; returns (best seconds, median seconds, last result)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times)), out


def TimeLegs(run, starts, repeats):
    """run(b, e) on every leg [b, e) (legs start from reset: independent), repeats passes; returns
    (sum over legs of the per-leg best seconds, best pass, median pass, the last pass's outputs
    concatenated), as the driver times its side."""
    legs = list(zip(starts[:-1], starts[1:]))
    best, passes, outs = [math.inf] * len(legs), [], []
    for _ in range(repeats):
        total, outs = 0.0, []
        for i, (b, e) in enumerate(legs):
            t0 = time.perf_counter()
            o = run(b, e)
            dt = time.perf_counter() - t0
            best[i] = min(best[i], dt)
            total += dt
            outs.append(o)
        passes.append(total)
    joined = tuple(np.concatenate([o[k] for o in outs]) for k in range(len(outs[0])))
    return sum(best), min(passes), float(np.median(passes)), joined


# ---------------------------------------------------------------- front end (numpy peer)
class FrontEndModel:
    """The filter's model and the K_e constants from the driver's frontend.json (the front-end
    configuration); Ad, Bd discretised here: expm([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]]."""

    def __init__(self, cfg):
        k, m = cfg["kalman"], cfg["kalman"]["motor"]
        kt = m["torque_constant"]
        a = np.zeros((4, 4))
        a[0, 0] = -m["resistance"] / m["inductance"]
        a[0, 1] = -(m["controller_gain"] + m["back_emf_constant"]) / m["inductance"]
        a[1, 0] = kt / m["inertia"]
        a[1, 1] = -m["viscous_friction"] / m["inertia"]
        a[1, 2] = -1.0 / m["inertia"]
        a[0, 3] = m["controller_gain"] / m["inductance"]
        e = scipy.linalg.expm(a * k["sample_period"])
        self.ad, self.bd = e[:3, :3].copy(), e[:3, 3].copy()
        self.q = np.array(k["process_noise"], dtype=float).reshape(3, 3)
        self.r = np.array(k["measurement_noise"], dtype=float).reshape(2, 2)
        if k["initial_covariance"] is not None:
            self.p0 = np.array(k["initial_covariance"], dtype=float).reshape(3, 3)
        else:
            g = np.array([[1.0, 0.0], [0.0, 1.0], [kt, -m["viscous_friction"]]])
            self.p0 = g @ self.r @ g.T + self.q
        self.kt, self.b = kt, m["viscous_friction"]
        self.threshold = k["setpoint_change_threshold"]
        en = cfg["energy"]
        self.res, self.ce, self.i_n = en["resistance"], en["back_emf_constant"], en["nominal_current"]
        self.use_filter = cfg["use_filter"]
        self.compensate = cfg["compensate_viscous_friction"]
        d = cfg["discretised"]
        self.ad_diff = float(np.max(np.abs(self.ad - np.array(d["Ad"]))))
        self.bd_diff = float(np.max(np.abs(self.bd - np.array(d["Bd"])[:, 0])))
        self.p0_diff = float(np.max(np.abs(self.p0 - np.array(d["P0"]))))


def KeAlpha(fm, cur, spd, vx, vy):
    if fm.compensate:
        cur = cur - fm.b * spd / fm.kt
    u = np.abs(np.abs(cur) * fm.res * np.sign(spd) + fm.ce * spd)
    num, den = float(np.sum(u * np.abs(cur))), float(np.sum(u))
    ke = num / (den * fm.i_n) if den > 0.0 else 0.0
    moving = math.hypot(vx, vy) > 0.0
    alpha = 0.0
    if moving:
        alpha = math.atan2(vy, vx) * (180.0 / math.pi)
        if alpha < 0.0:
            alpha += 360.0
        if alpha >= 360.0:
            alpha = 0.0
    return ke, alpha, moving


def FrontEndLoop(fm, frames, reset):
    """Per sample, per motor: one 3x3 Kalman filter each (numpy), then K_e."""
    n = frames.shape[0]
    ke, alpha = np.empty(n), np.empty(n)
    ad, adt, bd, q, r, p0, eye = fm.ad, fm.ad.T, fm.bd, fm.q, fm.r, fm.p0, np.eye(3)
    x = [None] * 3
    p = [None] * 3
    sp0 = [0.0] * 3
    started = [False] * 3
    for k in range(n):
        f = frames[k]
        if reset[k]:
            started = [False] * 3
        cur, spd = np.empty(3), np.empty(3)
        for m in range(3):
            i_meas, w_meas, u = f[m], f[3 + m], f[6 + m]
            if not fm.use_filter:
                cur[m], spd[m] = i_meas, w_meas
                continue
            if not started[m] or abs(u - sp0[m]) > fm.threshold:
                x[m] = np.array([i_meas, w_meas, fm.kt * i_meas - fm.b * w_meas])
                p[m] = p0.copy()
                sp0[m], started[m] = u, True
            else:
                xp = ad @ x[m] + bd * u
                pp = ad @ p[m] @ adt + q
                s = pp[:2, :2] + r
                kt_ = np.linalg.solve(s, pp[:2, :])  # K^T = S^-1 C P
                gain = kt_.T
                xp = xp + gain @ (np.array([i_meas, w_meas]) - xp[:2])
                ikc = eye.copy()
                ikc[:, :2] -= gain
                j = ikc @ pp @ ikc.T + gain @ r @ kt_
                p[m] = 0.5 * (j + j.T)
                x[m] = xp
            cur[m], spd[m] = x[m][0], x[m][1]
        ke[k], alpha[k], _ = KeAlpha(fm, cur, spd, f[9], f[10])
    return ke, alpha


def FrontEndVectorised(fm, frames, reset):
    """Per sample, the three motors' filters as stacked (3, 3) / (3, 3, 3) arrays."""
    n = frames.shape[0]
    ke, alpha = np.empty(n), np.empty(n)
    ad, adt, bd, q, r, p0 = fm.ad, fm.ad.T, fm.bd, fm.q, fm.r, fm.p0
    x = np.zeros((3, 3))
    p = np.broadcast_to(p0, (3, 3, 3)).copy()
    sp0 = np.zeros(3)
    started = np.zeros(3, dtype=bool)
    eye = np.broadcast_to(np.eye(3), (3, 3, 3))
    for k in range(n):
        f = frames[k]
        if reset[k]:
            started[:] = False
        i_meas, w_meas, u = f[0:3], f[3:6], f[6:9]
        init = ~started | (np.abs(u - sp0) > fm.threshold)
        xp = x @ adt + bd * u[:, None]
        pp = ad @ p @ adt + q
        kt_ = np.linalg.solve(pp[:, :2, :2] + r, pp[:, :2, :])  # (3, 2, 3)
        gain = kt_.transpose(0, 2, 1)
        e = np.stack((i_meas, w_meas), axis=1) - xp[:, :2]
        xp = xp + np.einsum("mij,mj->mi", gain, e)
        ikc = eye.copy()
        ikc[:, :, :2] -= gain
        j = ikc @ pp @ ikc.transpose(0, 2, 1) + gain @ r @ kt_
        p = 0.5 * (j + j.transpose(0, 2, 1))
        x = xp
        if init.any():
            x[init] = np.stack((i_meas, w_meas, fm.kt * i_meas - fm.b * w_meas), axis=1)[init]
            p[init] = p0
            sp0[init] = u[init]
            started[init] = True
        ke[k], alpha[k], _ = KeAlpha(fm, x[:, 0].copy(), x[:, 1].copy(), f[9], f[10])
    return ke, alpha


# ---------------------------------------------------------------- membership (numpy peer)
class Database:
    def __init__(self, j):
        s = j["surfaces"]
        self.names = [e["name"] for e in s]
        self.amp = np.array([e["amplitude"] for e in s], dtype=float)  # (S, 3)
        self.order = np.array([[e["order1"], e["order2"]] for e in s], dtype=float)
        self.phase = np.array([[e["phase1_degrees"], e["phase2_degrees"]] for e in s], dtype=float)
        self.sigma = np.array([e["sigma"] for e in s], dtype=float)
        self.a = float(j["memory_coefficient"])


DEG = math.pi / 180.0
INV_SQRT_2PI = 0.39894228040143267794
FLOOR = 1e-3


def WrapDegrees(a):
    w = np.fmod(a, 360.0)
    w = np.where(w < 0.0, w + 360.0, w)
    return np.where(w >= 360.0, 0.0, w)


def MembershipP(db, ke, alpha):
    """p (n x S): normalised Gaussian membership + floor, vectorised over samples (or one sample)."""
    a = WrapDegrees(np.asarray(alpha, dtype=float))[..., None]
    f = (db.amp[:, 0] + db.amp[:, 1] * np.cos(DEG * (db.order[:, 0] * a + db.phase[:, 0]))
         + db.amp[:, 2] * np.cos(DEG * (db.order[:, 1] * a + db.phase[:, 1])))
    z = (np.asarray(ke, dtype=float)[..., None] - f) / db.sigma
    p = INV_SQRT_2PI / db.sigma * np.exp(-0.5 * z * z) + FLOOR
    return p / p.sum(axis=-1, keepdims=True)


def MembershipLoop(db, ke, alpha, restart):
    n, s_count = ke.shape[0], db.sigma.shape[0]
    mem, label = np.empty((n, s_count)), np.empty(n, dtype=np.int64)
    s = None
    a = db.a
    for k in range(n):
        p = MembershipP(db, ke[k], alpha[k])
        s = p if restart[k] or s is None else (1.0 - a) * s + a * p
        m = s / s.sum()
        mem[k] = m
        label[k] = int(np.argmax(m))
    return mem, label


def MembershipBatch(db, ke, alpha, restart):
    p = MembershipP(db, ke, alpha)
    a = db.a
    s = np.empty_like(p)
    starts = np.flatnonzero(restart)
    ends = np.append(starts[1:], len(ke))
    for b, e in zip(starts, ends):
        s[b:e], _ = scipy.signal.lfilter([a], [1.0, -(1.0 - a)], p[b:e], axis=0, zi=((1.0 - a) * p[b])[None, :])
    m = s / s.sum(axis=1, keepdims=True)
    return m, np.argmax(m, axis=1)


# ---------------------------------------------------------------- detectors (sklearn / xgboost peer)
def ReadDetectorCsv(path):
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    d = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {"header": header, "model_surface": d[:, 0].astype(int), "data_surface": d[:, 1].astype(int),
            "directions": d[:, 2].astype(int), "y": d[:, 3].astype(int), "X": np.ascontiguousarray(d[:, 4:])}


def PeerModel(name, ours, threads):
    """The peer estimator for one of our models, with our parameters (ours = the driver's params)."""
    p = ours["params"]
    if name == "mlp":
        epochs = p["epochs"]
        mlp = MLPClassifier(hidden_layer_sizes=tuple(p["hidden"]), activation="relu", solver="adam",
                            alpha=p["alpha"], batch_size=p["batch_size"], learning_rate_init=p["learning_rate"],
                            beta_1=p["beta1"], beta_2=p["beta2"], epsilon=p["epsilon"], max_iter=epochs,
                            shuffle=True, random_state=p["seed"], tol=0.0, n_iter_no_change=epochs + 1,
                            early_stopping=False)
        return make_pipeline(StandardScaler(), mlp) if p["standardize"] else mlp, \
            "StandardScaler + MLPClassifier(adam, no dropout, no early stopping)"
    if name == "logistic_regression":
        # Our tolerance is on max |dG| with G = (C sum -log p + ||W||^2 / 2) / (C n); sklearn 1.2's
        # lbfgs minimises sum -log p + ||W||^2 / (2 C) = n G with gtol on that gradient, so
        # tol = tolerance * n (set at fit time, n known there).
        lr = LogisticRegression(C=p["C"], multi_class="multinomial", solver="lbfgs", max_iter=p["max_iter"])
        return make_pipeline(StandardScaler(), lr) if p["standardize"] else lr, \
            "StandardScaler + LogisticRegression(multinomial, lbfgs)"
    if name in ("decision_tree", "decision_tree_exact"):
        return DecisionTreeClassifier(criterion="gini", random_state=p["seed"]), "DecisionTreeClassifier (exact splits)"
    if name == "random_forest":
        return RandomForestClassifier(n_estimators=p["num_trees"], n_jobs=threads, random_state=p["seed"]), \
            f"RandomForestClassifier(n_jobs={threads})"
    raise ValueError(name)


def XgbParams(ours):
    p = dict(ours["params"])
    rounds = int(p.pop("num_rounds"))
    return p, rounds


def TimePeer(name, ours, data, threads, repeats, latency_calls):
    xtr, ytr, xte, yte = data["xtr"], data["ytr"], data["xte"], data["yte"]
    fits, model = [], None
    if name == "xgboost":
        params, rounds = XgbParams(ours)
        desc = f"xgboost.train({rounds} rounds, the driver's booster params), inplace_predict"
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            booster = xgboost.train(params, xgboost.DMatrix(xtr, label=ytr), num_boost_round=rounds)
            fits.append((time.perf_counter() - t0, time.process_time() - c0))
            model = booster if model is None else model
        proba = model.inplace_predict(xte)
        predict_one = lambda row: model.inplace_predict(row)  # noqa: E731
    else:
        for _ in range(repeats):
            est, desc = PeerModel(name, ours, threads)
            if name == "logistic_regression":
                key = "logisticregression__tol" if hasattr(est, "steps") else "tol"
                est.set_params(**{key: ours["params"]["tolerance"] * len(ytr)})
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                t0, c0 = time.perf_counter(), time.process_time()
                est.fit(xtr, ytr)
                fits.append((time.perf_counter() - t0, time.process_time() - c0))
            model = est if model is None else model
        proba = model.predict_proba(xte)
        if name == "random_forest":
            # Single-window latency on one thread, as ours (a 2-job predict_proba of one row spends
            # milliseconds starting joblib workers): the fitted forest with n_jobs=1.
            model.set_params(n_jobs=1)
            desc += ", predict_proba with n_jobs=1"
        predict_one = model.predict_proba
    label = np.argmax(proba, axis=1)
    rows = [xte[i % len(xte)].reshape(1, -1) for i in range(latency_calls)]
    for r in rows[:10]:
        predict_one(r)
    ns = []
    for r in rows:
        t0 = time.perf_counter_ns()
        predict_one(r)
        ns.append(time.perf_counter_ns() - t0)
    unknown = data["test_unknown"]
    out = {"estimator": desc, "fit_s": [f[0] for f in fits], "fit_cpu_s": [f[1] for f in fits],
           "median_fit_s": float(np.median([f[0] for f in fits])), "accuracy": float(np.mean(label == yte)),
           "accuracy_unknown_rows": float(np.mean(label[unknown] == yte[unknown])) if unknown.any() else None,
           "predict_latency": dict(LatencyStats(ns), call="inplace_predict(x.reshape(1, -1))" if name == "xgboost"
                                   else "predict_proba(x.reshape(1, -1))")}
    if name == "mlp":
        out["n_iter"] = int(model[-1].n_iter_ if hasattr(model, "steps") else model.n_iter_)
    if name == "logistic_regression":
        out["n_iter"] = int(np.max(model[-1].n_iter_ if hasattr(model, "steps") else model.n_iter_))
    return out, proba[:, 1]


# ---------------------------------------------------------------- report
def PrintTable(res):
    fe, mb, dt = res["frontend"], res["membership"], res["detectors"]
    d = res["data"]
    print(f"wheel energy: {d['frames']} frames ({d['frames_legs']} legs of {d['frames_surface']}, trial {d['frames_trial']}); "
          f"detectors: train {d['detector_train_rows']} rows, test {d['detector_test_rows']} rows"
          f"{' (SMOKE)' if res['smoke'] else ''}")
    rows = [("", "Underfoot", "peer", "ratio", "acc ours", "acc peer")]
    rows.append(("front end, ns/frame (numpy loop)", f"{fe['underfoot']['best_ns']:.0f}", f"{fe['numpy_loop']['best_ns']:.0f}",
                 f"{res['ratios']['frontend_vs_numpy_loop']['value']:.0f}x", "", ""))
    rows.append(("front end, ns/frame (numpy, 3 motors stacked)", "", f"{fe['numpy_vectorised']['best_ns']:.0f}",
                 f"{res['ratios']['frontend_vs_numpy_vectorised']['value']:.0f}x", "", ""))
    rows.append(("membership step, ns (numpy loop)", f"{mb['underfoot']['best_ns']:.1f}", f"{mb['numpy_loop']['best_ns']:.0f}",
                 f"{res['ratios']['membership_vs_numpy_loop']['value']:.0f}x", "", ""))
    rows.append(("membership, ns/sample (numpy batch)", "", f"{mb['numpy_batch']['best_ns']:.1f}",
                 f"{res['ratios']['membership_vs_numpy_batch']['value']:.1f}x", "", ""))
    for name, r in dt.items():
        if "skipped" in r:
            rows.append((f"{name}", "skipped", "", "", "", ""))
            continue
        u, p = r["underfoot"], r["peer"]
        rows.append((f"{name} fit, s", f"{u['median_fit_s']:.4f}", f"{p['median_fit_s']:.4f}",
                     f"{r['fit_speedup']:.1f}x", f"{100 * u['accuracy']:.2f}%", f"{100 * p['accuracy']:.2f}%"))
        rows.append((f"{name} 1-window predict, us", f"{u['predict_latency']['median_us']:.3f}",
                     f"{p['predict_latency']['median_us']:.1f}", f"{r['predict_latency_speedup']:.0f}x", "", ""))
    widths = [max(len(row[i]) for row in rows) for i in range(6)]
    for row in rows:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    print(f"K_e max |numpy - C++| = {fe['max_abs_diff_loop']:.2e} (loop), {fe['max_abs_diff_vectorised']:.2e} (stacked); "
          f"membership max diff {mb['max_abs_diff_loop']:.2e} / {mb['max_abs_diff_batch']:.2e}, "
          f"label mismatches {mb['label_mismatches_loop']} / {mb['label_mismatches_batch']}")


# ---------------------------------------------------------------- main
def Main():
    root = pathlib.Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build-dir", default=str(root / "build" / "release"))
    AddSizeArgs(p, FULL, SMOKE)
    p.add_argument("--memory", type=float, default=0.1, help="membership memory coefficient a")
    p.add_argument("--threads", type=int, default=2, help="simulation and random-forest threads (both sides)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--models", default=",".join(MODELS))
    p.add_argument("--keep-data", help="write the driver's files to this directory (kept) instead of a temporary one")
    p.add_argument("--out", help="default bench/results/wheel_energy.json (--smoke: a temporary file)")
    args = p.parse_args()
    driver = ResolveRun(args, FULL, SMOKE, "wheel_energy", root)
    if driver is None:
        return 2
    t_start = time.perf_counter()
    load_start = os.getloadavg()
    problems, notes = [], []
    tmp_ctx, work = WorkDir(args.keep_data, "wheel_energy")
    try:
        available = RunDriver(driver, ["models"])["models"]
        wanted = [m for m in args.models.split(",") if m]
        Log("Underfoot: data, front end, membership")
        ddata = RunDriver(driver, ["data", "--out-dir", work, "--model-trials", args.model_trials,
                                   "--detector-trials", args.detector_trials, "--test-trials", args.test_trials,
                                   "--windows-per-class", args.windows_per_class,
                                   "--test-windows-per-class", args.test_windows_per_class,
                                   "--unknown-windows-per-model", args.unknown_windows_per_model,
                                   "--frames-legs", args.frames_legs, "--memory", args.memory,
                                   "--repeats", args.cpp_repeats, "--threads", args.threads, "--seed", args.seed])
        run_models = []
        for m in wanted:
            if m not in available:
                print(f"note: {m}: this build's driver has no such detector model (ModelSpec lacks it): skipped")
                notes.append(f"{m} skipped: not in this build")
            elif m == "xgboost" and xgboost is None:
                print("note: xgboost: the Python package is missing: skipped")
                notes.append("xgboost skipped: no Python package")
            else:
                run_models.append(m)
        Log("Underfoot: detectors")
        ddet = RunDriver(driver, ["detectors", "--train", work / "detector_train.csv", "--test", work / "detector_test.csv",
                                  "--models", ",".join(run_models) or "none", "--repeats", args.repeats,
                                  "--latency-calls", args.latency_calls, "--threads", args.threads,
                                  "--mlp-epochs", args.mlp_epochs, "--trees", args.trees,
                                  "--xgb-rounds", args.xgb_rounds, "--predictions", work / "detector_proba_cpp.csv"]) \
            if run_models else {"models": {}}

        # ---- front end
        cfg = json.loads((work / "frontend.json").read_text())
        fm = FrontEndModel(cfg)
        raw = np.loadtxt(work / "frames.csv", delimiter=",", skiprows=1, ndmin=2)
        reset = raw[:, 1].astype(bool)
        frames = np.ascontiguousarray(raw[:, 2:])  # I0..2, w0..2, sp0..2, vx, vy
        cpp_fe = np.loadtxt(work / "frontend_cpp.csv", delimiter=",", skiprows=1, ndmin=2)
        if frames.shape[0] != ddata["frames"] or cpp_fe.shape[0] != frames.shape[0]:
            problems.append(f"frames: the driver reported {ddata['frames']}, the CSVs hold {frames.shape[0]} / {cpp_fe.shape[0]}")
        py_repeats = max(1, min(args.repeats, 3))
        Log(f"numpy: front end over {frames.shape[0]} frames (loop, then stacked), best of {py_repeats}")
        leg_starts = np.append(np.flatnonzero(reset), frames.shape[0])
        loop_best, loop_pass, loop_med, (ke_loop, alpha_loop) = TimeLegs(
            lambda b, e: FrontEndLoop(fm, frames[b:e], reset[b:e]), leg_starts, py_repeats)
        vec_best, vec_pass, vec_med, (ke_vec, alpha_vec) = TimeLegs(
            lambda b, e: FrontEndVectorised(fm, frames[b:e], reset[b:e]), leg_starts, py_repeats)
        n = frames.shape[0]
        d_loop = float(np.max(np.abs(ke_loop - cpp_fe[:, 0])))
        d_vec = float(np.max(np.abs(ke_vec - cpp_fe[:, 0])))
        d_alpha = float(max(np.max(np.abs(alpha_loop - cpp_fe[:, 1])), np.max(np.abs(alpha_vec - cpp_fe[:, 1]))))
        for what, dv in (("loop", d_loop), ("stacked", d_vec)):
            if not dv <= KE_TOLERANCE:
                problems.append(f"front end ({what}): max |K_e numpy - K_e C++| = {dv:.3e} > {KE_TOLERANCE:g}")
        if not d_alpha <= 1e-12:
            problems.append(f"front end: max |alpha numpy - alpha C++| = {d_alpha:.3e}")
        frontend = {
            "frames": n, "legs": ddata["frames_legs"],
            "timing": "each leg (from reset) timed on its own in every pass; best_ns = sum over legs of the per-leg "
                      "minimum / frames; best_pass_ns, median_ns over whole passes",
            "underfoot": {"best_ns": ddata["frontend_ns_per_frame"]["best"], "best_pass_ns": ddata["frontend_ns_per_frame"]["best_pass"],
                          "median_ns": ddata["frontend_ns_per_frame"]["median"],
                          "passes": ddata["repeats"], "call": "WheelEnergyFrontEnd::Step(frame) (3 MotorKalmanFilter<double> + K_e + alpha)"},
            "numpy_loop": {"best_ns": loop_best / n * 1e9, "best_pass_ns": loop_pass / n * 1e9, "median_ns": loop_med / n * 1e9,
                           "passes": py_repeats,
                           "how": "per sample, per motor: numpy 3x3 predict / Joseph update, np.linalg.solve for the gain"},
            "numpy_vectorised": {"best_ns": vec_best / n * 1e9, "best_pass_ns": vec_pass / n * 1e9, "median_ns": vec_med / n * 1e9,
                                 "passes": py_repeats,
                                 "how": "per sample, the 3 motors stacked: (3,3,3) matmul, batched np.linalg.solve"},
            "max_abs_diff_loop": d_loop, "max_abs_diff_vectorised": d_vec, "max_abs_diff_alpha": d_alpha,
            "ke_range": [float(cpp_fe[:, 0].min()), float(cpp_fe[:, 0].max())],
            "discretisation_max_abs_diff": {"Ad": fm.ad_diff, "Bd": fm.bd_diff, "P0": fm.p0_diff},
            "tolerance": KE_TOLERANCE,
        }

        # ---- membership
        db = Database(json.loads((work / "database.json").read_text()))
        moving = cpp_fe[:, 2].astype(bool)
        ke_in, alpha_in = cpp_fe[moving, 0], cpp_fe[moving, 1]
        cpp_m = np.loadtxt(work / "membership_cpp.csv", delimiter=",", skiprows=1, ndmin=2)
        restart = cpp_m[:, 0].astype(bool)
        mem_cpp, label_cpp = cpp_m[:, 1:-1], cpp_m[:, -1].astype(int)
        if mem_cpp.shape != (ke_in.shape[0], len(db.names)):
            problems.append(f"membership: the driver wrote {mem_cpp.shape}, expected {(ke_in.shape[0], len(db.names))}")
        Log(f"numpy: membership over {ke_in.shape[0]} samples (loop, then batch)")
        seq_starts = np.append(np.flatnonzero(restart), ke_in.shape[0])
        m_best, m_pass, m_med, (mem_loop, lab_loop) = TimeLegs(
            lambda b, e: MembershipLoop(db, ke_in[b:e], alpha_in[b:e], restart[b:e]), seq_starts, py_repeats)
        b_reps = max(py_repeats, 20)
        b_best, b_med, (mem_b, lab_b) = BestOf(lambda: MembershipBatch(db, ke_in, alpha_in, restart), b_reps)
        nm = ke_in.shape[0]
        dm_loop, dm_b = float(np.max(np.abs(mem_loop - mem_cpp))), float(np.max(np.abs(mem_b - mem_cpp)))

        def Mismatches(lab, mem):
            bad = np.flatnonzero(lab != label_cpp)
            # A label may differ only at a near-tie of the two largest memories.
            top2 = np.sort(mem_cpp[bad], axis=1)[:, -2:] if bad.size else np.zeros((0, 2))
            real = int(np.sum(top2[:, 1] - top2[:, 0] > 1e-12))
            return int(bad.size), real

        mis_loop, real_loop = Mismatches(lab_loop, mem_loop)
        mis_b, real_b = Mismatches(lab_b, mem_b)
        for what, dv, real in (("loop", dm_loop, real_loop), ("batch", dm_b, real_b)):
            if not dv <= MEMBERSHIP_TOLERANCE:
                problems.append(f"membership ({what}): max |m numpy - m C++| = {dv:.3e} > {MEMBERSHIP_TOLERANCE:g}")
            if real:
                problems.append(f"membership ({what}): {real} labels differ away from a tie")
        membership = {
            "samples": nm, "surfaces": db.names, "memory_coefficient": db.a,
            "underfoot": {"best_ns": ddata["membership_ns_per_step"]["best"], "best_pass_ns": ddata["membership_ns_per_step"]["best_pass"],
                          "median_ns": ddata["membership_ns_per_step"]["median"], "passes": ddata["repeats"],
                          "call": "SurfaceMembershipClassifier<HarmonicSurfaceModel, 5>::Step(ke, alpha, out)"},
            "numpy_loop": {"best_ns": m_best / nm * 1e9, "best_pass_ns": m_pass / nm * 1e9, "median_ns": m_med / nm * 1e9,
                           "passes": py_repeats,
                           "how": "per sample: memberships of the 4 surfaces as numpy arrays, EMA, argmax"},
            "numpy_batch": {"best_ns": b_best / nm * 1e9, "median_ns": b_med / nm * 1e9, "passes": b_reps,
                            "timing": "whole passes (best of passes)",
                            "how": "all memberships at once (numpy), the memory by scipy.signal.lfilter per leg (offline: "
                                   "needs the whole recording)"},
            "max_abs_diff_loop": dm_loop, "max_abs_diff_batch": dm_b,
            "label_mismatches_loop": mis_loop, "label_mismatches_batch": mis_b,
            "tolerance": MEMBERSHIP_TOLERANCE,
        }

        # ---- detectors
        tr, te = ReadDetectorCsv(work / "detector_train.csv"), ReadDetectorCsv(work / "detector_test.csv")
        if tr["X"].shape[0] != ddata["detector_train_rows"] or te["X"].shape[0] != ddata["detector_test_rows"]:
            problems.append("detector CSVs: row counts differ from the driver's report")
        data = {"xtr": tr["X"], "ytr": tr["y"], "xte": te["X"], "yte": te["y"],
                "test_unknown": te["data_surface"] == 4}
        cpp_proba = {}
        if run_models:
            with open(work / "detector_proba_cpp.csv", newline="") as f:
                rd = csv.reader(f)
                names = next(rd)
                vals = np.array([[float(v) for v in row] for row in rd])
            cpp_proba = {nme: vals[:, i] for i, nme in enumerate(names)}
        detectors = {}
        for m in wanted:
            if m not in run_models:
                detectors[m] = {"skipped": next(nt for nt in notes if nt.startswith(m + " "))}
                continue
            ours = ddet["models"][m]
            if "skipped" in ours:
                detectors[m] = {"skipped": ours["skipped"]}
                continue
            Log(f"peer: {m}")
            limit = threadpool_limits(1) if (threadpool_limits and m != "random_forest") else None
            try:
                peer, peer_p1 = TimePeer(m, ours, data, args.threads, args.repeats, args.peer_latency_calls)
            finally:
                if limit is not None:
                    limit.unregister()
            sub = ours.get("diagnostics", {}).get("subnormal_parameters", 0)
            if sub:
                notes.append(f"{m}: {sub} of {ours['diagnostics']['parameters']} fitted parameters are subnormal "
                             "(slow arithmetic on x86: the fit and the predict latency suffer)")
                print("note: " + notes[-1])
            ours_p1 = cpp_proba[m]
            ours_label, peer_label = (ours_p1 > 0.5).astype(int), (peer_p1 > 0.5).astype(int)
            unk = data["test_unknown"]
            lab_cpp = ours_label  # P(1) > 0.5 (ties, P = 0.5 exactly, go to class 0 on both sides)
            ours["accuracy_unknown_rows"] = float(np.mean(lab_cpp[unk] == data["yte"][unk])) if unk.any() else None
            detectors[m] = {
                "underfoot": ours, "peer": peer,
                "fit_speedup": peer["median_fit_s"] / ours["median_fit_s"],
                "fit_cpu_speedup": float(np.median(peer["fit_cpu_s"]) / max(np.median(ours["fit_cpu_s"]), 1e-9)),
                "predict_latency_speedup": peer["predict_latency"]["median_us"] / ours["predict_latency"]["median_us"],
                "accuracy_difference_points": 100.0 * (ours["accuracy"] - peer["accuracy"]),
                "label_agreement": float(np.mean(ours_label == peer_label)),
                "max_abs_proba_diff": float(np.max(np.abs(ours_p1 - peer_p1))),
            }
    except InputError as e:
        Log(f"error: {e}")
        return 2
    finally:
        if not args.keep_data:
            tmp_ctx.cleanup()
    load_end = os.getloadavg()

    ratios = {
        "frontend_vs_numpy_loop": Ratio(frontend["numpy_loop"]["best_ns"], frontend["underfoot"]["best_ns"],
                                        "numpy per-sample loop ns/frame / Underfoot ns/frame (best passes)"),
        "frontend_vs_numpy_vectorised": Ratio(frontend["numpy_vectorised"]["best_ns"], frontend["underfoot"]["best_ns"],
                                              "numpy, 3 motors stacked, ns/frame / Underfoot ns/frame"),
        "membership_vs_numpy_loop": Ratio(membership["numpy_loop"]["best_ns"], membership["underfoot"]["best_ns"],
                                          "numpy per-sample membership step ns / Underfoot Step ns"),
        "membership_vs_numpy_batch": Ratio(membership["numpy_batch"]["best_ns"], membership["underfoot"]["best_ns"],
                                           "numpy batch (whole recording) ns/sample / Underfoot Step ns (online)"),
    }
    for m, r in detectors.items():
        if "skipped" in r:
            continue
        ratios[f"{m}_fit_speedup"] = {"value": r["fit_speedup"], "what": "peer median fit s / Underfoot median fit s"}
        ratios[f"{m}_fit_cpu_speedup"] = {"value": r["fit_cpu_speedup"],
                                          "what": "peer median fit process CPU s / Underfoot's (all threads)"}
        ratios[f"{m}_predict_latency_speedup"] = {"value": r["predict_latency_speedup"],
                                                  "what": "peer median single-window predict us / Underfoot's"}
        ratios[f"{m}_accuracy_difference_points"] = {"value": r["accuracy_difference_points"],
                                                     "what": "100 x (Underfoot - peer) test accuracy"}
    result = {
        "generated_by": "bench/compare_wheel_energy.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": [pathlib.Path(sys.argv[0]).name] + sys.argv[1:],
        "smoke": args.smoke,
        "params": {k: getattr(args, k) for k in FULL} | {"memory": args.memory, "threads": args.threads, "seed": args.seed},
        "machine": dict(Machine(scipy=scipy.__version__, sklearn=sklearn.__version__,
                                xgboost=xgboost.__version__ if xgboost else None), compiler=ddata.get("compiler"), loadavg_start=list(load_start), loadavg_end=list(load_end),
                        peer_blas_threads="1 (threadpoolctl) except the random forest" if threadpool_limits else "default"),
        "data": {k: v for k, v in ddata.items() if k not in ("frontend_ns_per_frame", "membership_ns_per_step")},
        "frontend": frontend, "membership": membership, "detectors": detectors, "ratios": ratios,
        "notes": notes, "problems": problems, "wall_s": time.perf_counter() - t_start,
    }
    return FinishRun(result, args.out, PrintTable, load_start, load_end)

if __name__ == "__main__":
    sys.exit(Main())
