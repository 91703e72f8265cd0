#!/usr/bin/python3
"""Live cost per window of a recipe model (issue 21): Underfoot's RecipeWindowClassifier::Classify
against the same per-window loop in numpy + scikit-learn, in one run on identical windows, outputs
checked equal; and the replay speed of the whole live path (RecipeLiveRecognizer::Step).

Run with Debian's interpreter (numpy, scipy, scikit-learn), after a release build with the bench
targets:
    /usr/bin/python3 bench/compare_recipe_live.py --build-dir build/release \
        [--data ../shared/data/borealtc_husky] [--recipe recipes/borealtc.toml] [--model M] \
        [--runs CLASS/ID,...] [--passes 5] [--python-passes 1] [--quick] \
        [--out bench/results/recipe_live.json]

Steps:
  1. trains the model (`underfoot -q train --recipe R --data D -o WORK/model.ufm`: the recipe's
     100-tree forest, views full and required) unless --model names one;
  2. runs `underfoot_recipe_live_bench_driver --model M --data D --out-dir WORK [--runs ...]`: it
     takes every window of the chosen runs (every run with every stream, by default), checks that
     its windows equal PredictRecording's and the live replay's bit for bit, times Classify per
     window and the replay, and writes the windows' channel values and its outputs (features,
     probabilities, smoothed probabilities);
  3. reads the model file (envelope checked: size and CRC-32) and loads OUR forests into
     scikit-learn: one DecisionTreeClassifier per tree whose tree_ holds our nodes
     (sklearn.tree._tree.Tree.__setstate__) with a one-hot leaf per class, inside a
     RandomForestClassifier; its predict_proba (the mean of one-hot leaves) is then our vote share;
  4. per window, in one loop on the same windows: the features in numpy (the functions of
     bench/compare_borealtc.py: ChannelWindows, Corr, BandMask) and predict_proba on that one
     row, each timed with perf_counter_ns, --python-passes times; the features in two
     formulations, one loop each: "per_channel" (each channel's window a 1 x L matrix, one call
     per channel and statistic) and "stacked" (a feature block's channels stacked as the rows of
     one matrix: one call per statistic for all of them); the ratio is taken against the faster;
  5. checks (exit status 1 on a failure; a missed speed target is only a warning):
     - every feature equal to the driver's to REL_TOL relative (compare_borealtc.py's rule: the
       difference over max(|a|, |b|, 1e-6 x the column's largest |value|));
     - the forest conversion: our trees walked in numpy in double (x <= threshold, as Underfoot)
       on the driver's features give the driver's probabilities exactly, and walked on float32(x)
       (as sklearn compares) give sklearn's predict_proba exactly;
     - every window whose sklearn probabilities differ from Underfoot's is explained: either a
       numpy feature on the other side of a threshold than the C++ one (rounding of the
       features, within REL_TOL), or a feature whose float32 rounding equals the threshold that
       the double value exceeds (sklearn casts X to float32); both are counted;
     - the smoothed probabilities equal the HMM forward filter of compare_borealtc.Smooth over
       the driver's probabilities (1e-12);
  6. writes JSON: per-window median / p99 on both sides and their ratio (target 100x), the
     replay speed in multiples of real time (target 1000x), the checks, the machine, the
     versions and the commands.

--quick: two short runs, 3 passes (about 10 s with the training); the CI check. --skip-missing:
exit 77 (skipped) when the data folder, the programs or numpy/scikit-learn are missing.
Exit status 2 when a program fails.
"""
import argparse
import datetime
import json
import os
import pathlib
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

SKIP = 77
try:
    import numpy as np
    import scipy
    import sklearn
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.tree import DecisionTreeClassifier
    from sklearn.tree._tree import NODE_DTYPE, Tree

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    import compare_borealtc as cb  # noqa: E402  (its numpy features: the peer of ours)
    import bench_common as bc  # noqa: E402  (the model file's envelope)
except ImportError as e:  # pragma: no cover
    print(f"compare_recipe_live.py: {e} (use /usr/bin/python3)", file=sys.stderr)
    sys.exit(SKIP if "--skip-missing" in sys.argv else 2)

REL_TOL = 1e-8
SMOOTH_TOL = 1e-12
QUICK_RUNS = "ASPHALT/02,SANDY_LOAM/00"
TARGET_RATIO = 100.0
TARGET_REALTIME = 1000.0
WARMUP_WINDOWS = 20


def Log(msg):
    print(msg, file=sys.stderr, flush=True)


def Run(cmd, what, accept=(0,)):
    """Runs a program; exit status 2 when it fails (a status in `accept` is not a failure)."""
    Log("running " + " ".join(shlex.quote(str(c)) for c in cmd))
    t = time.perf_counter()
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode not in accept:
        Log(p.stdout[-3000:] + p.stderr[-3000:])
        Log(f"error: {what} exited with {p.returncode} (output above)")
        sys.exit(2)
    return p, wall


# ---------------------------------------------------------------- the model file

class OurForest:
    """Our random-forest payload (src/models/classifier.cpp, RandomForestClassifier::ToJson): one
    flat node array, tree t in [tree_roots[t], tree_roots[t + 1]), absolute child indices, leaves
    with feature = -1; x goes left when x[feature] <= threshold; the probability is the vote share."""

    def __init__(self, clf):
        if clf["type"] != "random_forest":
            raise ValueError(f"the view's classifier is {clf['type']!r}, not a random_forest")
        self.dim, self.C = int(clf["dim"]), int(clf["num_classes"])
        self.feature = np.asarray(clf["feature"], dtype=np.int64)
        self.threshold = np.asarray(clf["threshold"], dtype=np.float64)
        self.left = np.asarray(clf["left"], dtype=np.int64)
        self.right = np.asarray(clf["right"], dtype=np.int64)
        self.value = np.asarray(clf["value"], dtype=np.int64)
        self.roots = np.asarray(clf["tree_roots"], dtype=np.int64)
        self.ends = np.append(self.roots[1:], len(self.feature))
        self.leaf = self.feature < 0
        inner = ~self.leaf
        # Training puts every threshold on a float32 value (models/train/random_forest_train.hpp).
        thr = self.threshold[inner]
        self.thresholds_are_float32 = bool(np.all(thr.astype(np.float32).astype(np.float64) == thr))

    def Walk(self, X):
        """Vote shares for the rows of X, comparing X's own values (pass float32-rounded X to walk
        as sklearn does); also the leaf of every (row, tree)."""
        n = X.shape[0]
        counts = np.zeros((n, self.C))
        leaves = np.empty((n, len(self.roots)), dtype=np.int64)
        rows = np.arange(n)
        for t, root in enumerate(self.roots):
            node = np.full(n, root)
            active = np.flatnonzero(~self.leaf[node])
            while active.size:
                nd = node[active]
                go_left = X[active, self.feature[nd]] <= self.threshold[nd]
                node[active] = np.where(go_left, self.left[nd], self.right[nd])
                active = active[~self.leaf[node[active]]]
            leaves[:, t] = node
            np.add.at(counts, (rows, self.value[node]), 1.0)
        return counts / float(len(self.roots)), leaves

    def Sklearn(self):
        """The same trees as a fitted sklearn RandomForestClassifier (one-hot leaves)."""
        trees = []
        n_classes = np.array([self.C], dtype=np.intp)
        for b, e in zip(self.roots, self.ends):
            k = int(e - b)
            f = self.feature[b:e]
            leaf = f < 0
            nodes = np.zeros(k, dtype=NODE_DTYPE)
            nodes["left_child"] = np.where(leaf, -1, self.left[b:e] - b)
            nodes["right_child"] = np.where(leaf, -1, self.right[b:e] - b)
            nodes["feature"] = np.where(leaf, -2, f)
            nodes["threshold"] = np.where(leaf, -2.0, self.threshold[b:e])
            nodes["n_node_samples"] = 1
            nodes["weighted_n_node_samples"] = 1.0
            values = np.zeros((k, 1, self.C))
            values[np.arange(k), 0, self.value[b:e]] = 1.0
            depth = np.zeros(k, dtype=np.int64)  # children come after their parent
            for i in range(k):
                if not leaf[i]:
                    depth[nodes["left_child"][i]] = depth[nodes["right_child"][i]] = depth[i] + 1
            tree = Tree(self.dim, n_classes, 1)
            tree.__setstate__({"max_depth": int(depth.max()), "node_count": k, "nodes": nodes,
                               "values": values})
            dt = DecisionTreeClassifier()
            dt.tree_ = tree
            dt.n_features_in_ = self.dim
            dt.n_outputs_ = 1
            dt.classes_ = np.arange(self.C)
            dt.n_classes_ = self.C
            dt.max_features_ = self.dim
            trees.append(dt)
        rf = RandomForestClassifier(n_estimators=len(trees), n_jobs=None)
        rf.estimators_ = trees
        rf.n_features_in_ = self.dim
        rf.n_outputs_ = 1
        rf.classes_ = np.arange(self.C)
        rf.n_classes_ = self.C
        return rf


# ---------------------------------------------------------------- numpy features of one window
class WindowFeatures:
    """compare_borealtc.RunFeatures' feature blocks on one window, in two formulations:
    per channel: each channel's window as a 1 x L matrix through compare_borealtc's functions
        (ChannelWindows.Stat / Spectrum, Corr), one call per channel and statistic;
    stacked: a block's channels stacked as the rows of one k x L matrix, so that each statistic,
        spectrum and correlation is one numpy call over all the block's channels (the batch
        functions treat rows as windows; here the rows are the channels of one window)."""

    def __init__(self, recipe, stacked):
        self.recipe, self.stacked = recipe, stacked
        self.fs = recipe.clock_rate
        self.n = len(recipe.feature_names)
        self.masks, self.first = {}, []
        col = 0
        for i, blk in enumerate(recipe.blocks):
            self.first.append(col)
            col += len(blk["names"])
            if blk["kind"] == "bands":
                f = (np.arange(blk["nfft"] // 2 + 1) * self.fs) / blk["nfft"]
                self.masks[i] = np.stack([cb.BandMask(f, lo, hi, self.fs) for lo, hi in blk["bands"]],
                                         axis=1).astype(np.float64)

    def __call__(self, window):
        """window: channel name -> its L values, for the channels the view may use."""
        return self._Stacked(window) if self.stacked else self._PerChannel(window)

    def _PerChannel(self, window):
        F = np.full(self.n, np.nan)
        cw = {}

        def Win(c):
            if c not in cw:
                cw[c] = cb.ChannelWindows(window[c][None, :], self.fs)
            return cw[c]

        col = 0
        for i, blk in enumerate(self.recipe.blocks):
            if blk["kind"] == "stats":
                for c in blk["channels"]:
                    for s in blk["stats"]:
                        if c in window:
                            F[col] = Win(c).Stat(s)[0]
                        col += 1
            elif blk["kind"] == "bands":
                nb = len(blk["bands"])
                for c in blk["channels"]:
                    if c in window:
                        e = Win(c).Spectrum(blk["nfft"], blk["window"]) @ self.masks[i]
                        F[col:col + nb] = np.log(e[0] + 1e-12) if blk["log"] else e[0]
                    col += nb
            else:
                for a, b in blk["pairs"]:
                    if a in window and b in window:
                        F[col] = cb.Corr(Win(a), Win(b))[0]
                    col += 1
        return F

    def _Stacked(self, window):
        F = np.full(self.n, np.nan)
        for i, blk in enumerate(self.recipe.blocks):
            col = self.first[i]
            if blk["kind"] == "corr":
                rows = [j for j, (a, b) in enumerate(blk["pairs"]) if a in window and b in window]
                if rows:
                    A = cb.ChannelWindows(np.stack([window[blk["pairs"][j][0]] for j in rows]), self.fs)
                    B = cb.ChannelWindows(np.stack([window[blk["pairs"][j][1]] for j in rows]), self.fs)
                    F[col + np.asarray(rows)] = cb.Corr(A, B)
                continue
            rows = [j for j, c in enumerate(blk["channels"]) if c in window]
            if not rows:
                continue
            cw = cb.ChannelWindows(np.stack([window[blk["channels"][j]] for j in rows]), self.fs)
            if blk["kind"] == "stats":
                k = len(blk["stats"])
                V = np.stack([cw.Stat(s) for s in blk["stats"]], axis=1)  # channels x stats
            else:
                k = len(blk["bands"])
                V = cw.Spectrum(blk["nfft"], blk["window"]) @ self.masks[i]
                if blk["log"]:
                    V = np.log(V + 1e-12)
            idx = (col + k * np.asarray(rows))[:, None] + np.arange(k)
            F[idx] = V
        return F


# ---------------------------------------------------------------- helpers
def Stats(ns):
    a = np.asarray(ns, dtype=np.float64) / 1e3
    if a.size == 0:
        return {"calls": 0}
    q = lambda p: float(np.sort(a)[min(a.size - 1, max(0, int(np.ceil(p * a.size)) - 1))])  # noqa: E731
    return {"calls": int(a.size), "median_us": q(0.5), "p99_us": q(0.99), "mean_us": float(a.mean()),
            "min_us": float(a.min()), "max_us": float(a.max())}


def RelDiff(A, B):
    """compare_borealtc's relative difference, per column scale; NaN where both are NaN."""
    scale = cb.FLOOR_FRACTION * np.nanmax(np.maximum(np.abs(A), np.abs(B)), axis=0)
    den = np.maximum(np.maximum(np.abs(A), np.abs(B)), np.maximum(scale, 1e-300))
    with np.errstate(invalid="ignore"):
        return np.abs(A - B) / den


def CpuFlags():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                return [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in flags]
    except OSError:
        pass
    return []


FORMULATIONS = ("per_channel", "stacked")


def PeerLoop(wf, views, windows, win_view, F, C, passes):
    """The per-window loop: features, then predict_proba on the one row, each timed."""
    N = len(windows)
    X = np.full((N, F), np.nan)
    P = np.zeros((N, C))
    t_feat = np.zeros((passes, N), dtype=np.int64)
    t_pred = np.zeros((passes, N), dtype=np.int64)
    for i in range(min(WARMUP_WINDOWS, N)):  # warm-up: first calls load code, fill caches
        v = views[win_view[i]]
        v["sklearn"].predict_proba(wf(windows[i])[v["columns"]].reshape(1, -1))
    Log(f"numpy ({'stacked' if wf.stacked else 'per channel'}) + sklearn: {N} windows x {passes} pass(es)")
    clock = time.perf_counter_ns
    t_loop = time.perf_counter()
    for p in range(passes):
        for i in range(N):
            v = views[win_view[i]]
            w = windows[i]
            t0 = clock()
            x = wf(w)
            t1 = clock()
            proba = v["sklearn"].predict_proba(x[v["columns"]].reshape(1, -1))
            t2 = clock()
            t_feat[p, i] = t1 - t0
            t_pred[p, i] = t2 - t1
            if p == 0:
                X[i] = x
                P[i] = proba[0]
    return {"X": X, "P": P, "t_feat": t_feat, "t_pred": t_pred, "loop_s": time.perf_counter() - t_loop}


def CheckFeatures(recipe, feat_names, Xn, Xc, failures, what):
    """The numpy features against the driver's (NaN where a window's view lacks the stream)."""
    nan_mismatch = int(np.count_nonzero(np.isnan(Xn) != np.isnan(Xc)))
    if nan_mismatch:
        failures.append(f"{what}: {nan_mismatch} feature values are empty on one side only")
    rel = RelDiff(Xn, Xc)
    rel = np.where(np.isnan(rel), 0.0, rel)
    worst = np.unravel_index(int(np.argmax(rel)), rel.shape)
    max_rel = float(rel[worst])
    blocks = {}
    for j, name in enumerate(feat_names):
        st = blocks.setdefault(recipe.feature_block[j], {"features": 0, "max_rel_diff": 0.0, "feature": None})
        st["features"] += 1
        if rel[:, j].max() >= st["max_rel_diff"]:
            st["max_rel_diff"], st["feature"] = float(rel[:, j].max()), name
    if max_rel > REL_TOL:
        failures.append(f"{what}: features differ by {max_rel:.3g} relative > {REL_TOL} "
                        f"({int(np.count_nonzero(rel > REL_TOL))} values; worst {feat_names[worst[1]]} "
                        f"in window {worst[0]}: numpy {Xn[worst]!r}, Underfoot {Xc[worst]!r})")
    return {"max_rel_diff": max_rel, "worst_feature": feat_names[worst[1]], "empty_mismatch": nan_mismatch,
            "blocks": blocks}


def CheckProbabilities(views, win_view, win_run, meta, feat_names, Xc, Pc, Xn, Pn, failures, what):
    """sklearn's predict_proba (on the numpy features) against Underfoot's, every difference
    explained: our trees walked in numpy on each side's features, in double and in float32."""
    N = len(win_view)
    prob = {"windows": N, "thresholds_are_float32": True, "conversion_exact": True,
            "sklearn_equals_float32_walk": True, "differ": 0, "differ_labels": 0,
            "max_abs_diff": 0.0, "cause_feature_rounding": 0, "cause_float32_cast": 0, "unexplained": 0,
            "sklearn_on_underfoot_features_differ": 0, "tree_leaves_differing": 0, "examples": []}
    for vi, v in enumerate(views):
        m = np.flatnonzero(win_view == vi)
        if m.size == 0:
            continue
        cols, forest = v["columns"], v["forest"]
        Qc, Qn = Xc[m][:, cols], Xn[m][:, cols]
        prob["thresholds_are_float32"] &= forest.thresholds_are_float32
        Pd_c, leaves_dc = forest.Walk(Qc)  # Underfoot's rule on Underfoot's features
        Pf_c, _ = forest.Walk(Qc.astype(np.float32).astype(np.float64))  # sklearn's rule
        Pd_n, _ = forest.Walk(Qn)
        Pf_n, leaves_fn = forest.Walk(Qn.astype(np.float32).astype(np.float64))
        if not np.array_equal(Pd_c, Pc[m]):
            prob["conversion_exact"] = False
            failures.append(f"{what}: view {v['name']}: our forest walked in numpy differs from the driver's "
                            f"probabilities in {int(np.count_nonzero((Pd_c != Pc[m]).any(axis=1)))} windows")
        if not np.array_equal(Pf_n, Pn[m]):
            prob["sklearn_equals_float32_walk"] = False
            failures.append(f"{what}: view {v['name']}: sklearn's predict_proba differs from the float32 walk "
                            f"of our forest in {int(np.count_nonzero((Pf_n != Pn[m]).any(axis=1)))} windows")
        Psk_c = v["sklearn"].predict_proba(Qc)  # sklearn on Underfoot's own features (one batch call)
        prob["sklearn_on_underfoot_features_differ"] += int(np.count_nonzero((Psk_c != Pc[m]).any(axis=1)))
        if not np.array_equal(Psk_c, Pf_c):
            failures.append(f"{what}: view {v['name']}: sklearn on Underfoot's features differs from the float32 walk")
        differ = (Pn[m] != Pc[m]).any(axis=1)
        prob["differ"] += int(np.count_nonzero(differ))
        prob["max_abs_diff"] = max(prob["max_abs_diff"], float(np.max(np.abs(Pn[m] - Pc[m]))))
        prob["differ_labels"] += int(np.count_nonzero(Pn[m].argmax(axis=1) != Pc[m].argmax(axis=1)))
        feat_round = (Pd_n != Pc[m]).any(axis=1)            # numpy's features cross a threshold
        cast = ~feat_round & (Pf_n != Pd_n).any(axis=1)     # float32(x) == threshold < x
        prob["cause_feature_rounding"] += int(np.count_nonzero(differ & feat_round))
        prob["cause_float32_cast"] += int(np.count_nonzero(differ & cast))
        prob["unexplained"] += int(np.count_nonzero(differ & ~feat_round & ~cast))
        prob["tree_leaves_differing"] += int(np.count_nonzero(leaves_fn != leaves_dc))
        for k in np.flatnonzero(differ)[:5]:
            i = int(m[k])
            t = int(np.flatnonzero(leaves_fn[k] != leaves_dc[k])[0])
            node, xd, xf = int(forest.roots[t]), Qc[k], Qn[k].astype(np.float32)
            while not forest.leaf[node]:  # the first node of tree t where the two walks part
                f, thr = forest.feature[node], forest.threshold[node]
                a, b = xd[f] <= thr, float(xf[f]) <= thr
                if a != b:
                    prob["examples"].append({
                        "window": i, "run": meta["runs"][win_run[i]]["name"], "tree": t, "node": int(node),
                        "feature": feat_names[cols[f]], "threshold": float(thr),
                        "underfoot_value": float(xd[f]), "numpy_value": float(Qn[k][f]),
                        "numpy_value_float32": float(xf[f]),
                        "underfoot_probabilities": Pc[i].tolist(), "sklearn_probabilities": Pn[i].tolist()})
                    break
                node = int(forest.left[node] if a else forest.right[node])
    if not prob["thresholds_are_float32"]:
        failures.append(f"{what}: a threshold of our forest is not a float32 value")
    if prob["unexplained"]:
        failures.append(f"{what}: {prob['unexplained']} windows' probabilities differ for no reason found")
    return prob


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default="build/release")
    ap.add_argument("--underfoot", help="the CLI (default BUILD/underfoot)")
    ap.add_argument("--driver", help="default BUILD/bench/underfoot_recipe_live_bench_driver")
    ap.add_argument("--data", default="../shared/data/borealtc_husky")
    ap.add_argument("--recipe", default="recipes/borealtc.toml")
    ap.add_argument("--model", help="a recipe_model file trained on --recipe (default: train one)")
    ap.add_argument("--runs", help="CLASS/ID,... (default: every run with every stream; "
                    f"--quick: {QUICK_RUNS})")
    ap.add_argument("--passes", type=int, help="driver passes over the windows (default 5, --quick 3)")
    ap.add_argument("--python-passes", type=int, default=1, help="numpy/sklearn passes (default 1)")
    ap.add_argument("--quick", action="store_true", help="two short runs: the CI check")
    ap.add_argument("--skip-missing", action="store_true",
                    help=f"exit {SKIP} when the data or the programs are missing (CTest: skipped)")
    ap.add_argument("--out", default="bench/results/recipe_live.json")
    ap.add_argument("--work-dir", help="default: a new temporary directory")
    args = ap.parse_args()

    build = pathlib.Path(args.build_dir)
    exe = pathlib.Path(args.underfoot or build / "underfoot")
    driver = pathlib.Path(args.driver or build / "bench" / "underfoot_recipe_live_bench_driver")
    missing = [str(p) for p in (pathlib.Path(args.data), exe, driver, pathlib.Path(args.recipe))
               if not p.exists()]
    if missing:
        Log(f"error: missing {', '.join(missing)}")
        return SKIP if args.skip_missing else 2
    runs = args.runs or (QUICK_RUNS if args.quick else None)
    passes = args.passes or (3 if args.quick else 5)
    work = pathlib.Path(args.work_dir or tempfile.mkdtemp(prefix="recipe_live_"))
    work.mkdir(parents=True, exist_ok=True)
    status = Compare(args, exe, driver, runs, passes, work)
    if args.work_dir is None and status == 0:
        shutil.rmtree(work)  # the model and the windows: about 20 MB (kept when something failed)
    elif status != 0:
        Log(f"the driver's files are in {work}")
    return status


def Compare(args, exe, driver, runs, passes, work):
    """Steps 1-6 of the module's docstring; the exit status."""
    load_start = os.getloadavg()
    commands = [" ".join(shlex.quote(a) for a in [sys.executable] + sys.argv)]

    # ---- 1. the model
    train_s = None
    model_path = pathlib.Path(args.model) if args.model else work / "model.ufm"
    if not args.model:
        cmd = [exe, "-q", "train", "--recipe", args.recipe, "--data", args.data, "-o", model_path]
        _, train_s = Run(cmd, "underfoot train")
        commands.append(" ".join(map(str, cmd)))

    # ---- 2. the driver
    cmd = [driver, "--model", model_path, "--data", args.data, "--out-dir", work, "--passes", passes,
           "--replay-passes", passes]
    if runs:
        cmd += ["--runs", runs]
    # The driver exits 1 when its own checks fail (its windows against PredictRecording's and the
    # live replay's); it still writes meta.json, which says what failed.
    _, driver_wall = Run(cmd, "driver", accept=(0, 1))
    commands.append(" ".join(map(str, cmd)))
    meta = json.loads((work / "meta.json").read_text())
    if not meta["checks"]["passed"]:
        Log("error: the driver's own checks failed: " + json.dumps(meta["checks"]["failures"]))
        return 1
    classes, chan_names, feat_names = meta["classes"], meta["channel_names"], meta["feature_names"]
    C, F, L = len(classes), len(feat_names), int(meta["window_samples"])
    chans = np.fromfile(work / "channels.f64", dtype=np.float64)
    out = np.fromfile(work / "outputs.f64", dtype=np.float64).reshape(-1, F + 2 * C)
    W = meta["windows"]
    N = len(W["run"])
    win_run, win_start, win_view = (np.asarray(W[k], dtype=np.int64) for k in ("run", "start", "view"))
    Xc, Pc, Sc = out[:, :F], out[:, F:F + C], out[:, F + C:]

    # ---- 3. the model and its recipe, on the Python side
    payload = bc.ReadModelFile(model_path)
    recipe_file = work / "model_recipe.toml"
    recipe_file.write_text(payload["recipe_text"])
    recipe = cb.Recipe(recipe_file)
    failures = []
    if recipe.feature_names != feat_names:
        failures.append("the numpy recipe's feature names differ from the model's")
    stream_names = list(recipe.streams)
    views = []
    for v in payload["views"]:
        forest = OurForest(v["classifier"])
        streams = set(v["streams"])  # stream names
        if not streams <= set(stream_names):
            raise ValueError(f"view {v['name']}: streams {v['streams']} are not the recipe's {stream_names}")
        usable = [c for c in chan_names if recipe.channel_streams[c] <= streams]
        views.append({"name": v["name"], "columns": np.asarray(v["columns"], dtype=np.int64),
                      "forest": forest, "sklearn": forest.Sklearn(), "usable": usable,
                      "priors": np.asarray(v["priors"], dtype=np.float64)})
    run_chans = []
    for r in meta["runs"]:
        n = int(r["clock_samples"])
        base = int(r["channel_offset"])
        run_chans.append({c: chans[base + i * n: base + (i + 1) * n] for i, c in enumerate(chan_names)})

    # ---- 4. the per-window loop: numpy features, then predict_proba on the one row; both
    # formulations of the features, one after the other, on the same windows
    windows = [{c: run_chans[win_run[i]][c][win_start[i]:win_start[i] + L] for c in views[win_view[i]]["usable"]}
               for i in range(N)]
    loops = {}
    for name in FORMULATIONS:
        loops[name] = PeerLoop(WindowFeatures(recipe, stacked=name == "stacked"), views, windows, win_view,
                               F, C, args.python_passes)

    # ---- 5. checks (each formulation's features and probabilities against the driver's)
    checks = {}
    for name, lp in loops.items():
        checks[name] = {"features": CheckFeatures(recipe, feat_names, lp["X"], Xc, failures, name),
                        "probabilities": CheckProbabilities(views, win_view, win_run, meta, feat_names, Xc, Pc,
                                                            lp["X"], lp["P"], failures, name)}
    fs_diff = RelDiff(loops["per_channel"]["X"], loops["stacked"]["X"])
    formulations_max_rel = float(np.nanmax(fs_diff)) if N else 0.0
    # Smoothing: the HMM forward filter over the driver's probabilities, restarted at each run.
    smooth_max = 0.0
    for ri in range(len(meta["runs"])):
        idx = np.flatnonzero(win_run == ri)
        if idx.size == 0:
            continue
        # The live smoother restarts per recording only (not after a skipped window), so the
        # window ordinal stands for the start: compare_borealtc.Smooth then restarts at runs only.
        Wd = {"run_index": np.zeros(N, dtype=np.int64), "start_i": np.zeros(N, dtype=np.int64)}
        Wd["start_i"][idx] = np.arange(idx.size)
        S = cb.Smooth(recipe, Pc[idx], views[0]["priors"], Wd, idx)
        smooth_max = max(smooth_max, float(np.max(np.abs(S - Sc[idx]))))
    if smooth_max > SMOOTH_TOL:
        failures.append(f"smoothed probabilities differ from the numpy HMM by {smooth_max:.3g}")

    # ---- 6. figures (full-view windows: the 138-feature model)
    timing = meta["timing"]
    full = win_view == 0
    py = {}
    for name, lp in loops.items():
        tf, tp = lp["t_feat"][:, full].ravel(), lp["t_pred"][:, full].ravel()
        py[name] = {"features_plus_predict_proba": Stats(tf + tp), "features": Stats(tf),
                    "predict_proba": Stats(tp), "loop_s": lp["loop_s"], "passes": args.python_passes}
        if args.python_passes > 1:  # less sensitive to other processes: each window's best pass
            py[name]["features_plus_predict_proba_per_window_min"] = Stats(
                (lp["t_feat"] + lp["t_pred"])[:, full].min(axis=0))
        if np.any(~full):
            py[name]["required_view_features_plus_predict_proba"] = Stats(
                (lp["t_feat"] + lp["t_pred"])[:, ~full].ravel())
    best = min(FORMULATIONS, key=lambda k: py[k]["features_plus_predict_proba"]["median_us"])
    py["fastest"] = best
    py["clock_overhead_ns"] = min(-(time.perf_counter_ns() - time.perf_counter_ns()) for _ in range(1000))
    cpp = timing["classify_full_view"]
    ratio_median = py[best]["features_plus_predict_proba"]["median_us"] / cpp["median_us"]
    ratio_p99 = py[best]["features_plus_predict_proba"]["p99_us"] / cpp["p99_us"]
    replay = timing["replay"]
    hop_s = meta["hop_samples"] / meta["clock_rate_hz"]
    ratios = {
        "per_window_median": {"value": ratio_median, "peer": best, "target": TARGET_RATIO,
                              "meets_target": ratio_median >= TARGET_RATIO},
        "per_window_min_median": {"value": (
            py[best]["features_plus_predict_proba_per_window_min"]["median_us"]
            / timing["classify_full_view_per_window_min"]["median_us"]) if args.python_passes > 1 else None,
            "peer": best},
        "per_window_p99": {"value": ratio_p99, "peer": best},
        "per_window_median_per_channel": {
            "value": py["per_channel"]["features_plus_predict_proba"]["median_us"] / cpp["median_us"]},
        "features_median": {"value": py[best]["features"]["median_us"] / timing["features_only_full_view"]["median_us"]},
        "predict_proba_median": {"value": py[best]["predict_proba"]["median_us"]
                                 / timing["forest_only_full_view"]["median_us"]},
        "replay_realtime_multiple": {"value": replay["realtime_multiple"], "target": TARGET_REALTIME,
                                     "meets_target": replay["realtime_multiple"] >= TARGET_REALTIME},
        # One window per hop: the per-window loop alone keeps up with hop_s / its median time.
        "numpy_sklearn_window_loop_realtime_multiple": {
            "value": hop_s / (1e-6 * py[best]["features_plus_predict_proba"]["median_us"])},
    }
    load_end = os.getloadavg()
    doc = {
        "generator": "bench/compare_recipe_live.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "quick": bool(args.quick), "recipe": str(args.recipe), "data": str(args.data),
        "model": {"file": str(model_path) if args.model else "(trained by this run)",
                  "train_wall_s": train_s, "views": [{"name": v["name"], "features": int(len(v["columns"])),
                                                      "trees": int(len(v["forest"].roots)),
                                                      "nodes": int(len(v["forest"].feature))} for v in views]},
        "runs": [{"name": r["name"], "duration_s": r["duration_s"], "windows": r["windows"]} for r in meta["runs"]],
        "windows": N, "full_view_windows": int(np.count_nonzero(full)),
        "machine": dict(cb.Machine(), cpu_flags=CpuFlags(), loadavg_start=load_start, loadavg_end=load_end),
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "sklearn": sklearn.__version__,
                     "python": platform.python_version(), "compiler": meta["compiler"]},
        "commands": commands,
        "timing": {"underfoot": timing, "numpy_sklearn": py, "driver_wall_s": driver_wall},
        "ratios": ratios,
        "checks": {"feature_rel_tol": REL_TOL, "formulations": checks,
                   "formulations_max_rel_diff_between_them": formulations_max_rel,
                   "smoothed_max_abs_diff": smooth_max, "smoothed_tol": SMOOTH_TOL,
                   "driver": meta["checks"], "failures": failures, "passed": not failures},
    }
    outp = pathlib.Path(args.out)
    outp.parent.mkdir(parents=True, exist_ok=True)
    outp.write_text(json.dumps(doc, indent=1, default=lambda o: o.item()) + "\n")  # numpy scalars

    print(f"{N} windows ({int(np.count_nonzero(full))} full view) of {len(meta['runs'])} runs; "
          f"{meta['compiler']}; numpy {np.__version__}, sklearn {sklearn.__version__}; "
          f"load {load_start[0]:.1f} -> {load_end[0]:.1f}")
    print(f"{'per window, full view (us)':<50}{'median':>10}{'p99':>10}")
    rows = [("Underfoot Classify (features + forest + HMM)", cpp),
            ("  features only (FeaturePlan::Compute)", timing["features_only_full_view"]),
            ("  forest only (PredictProba)", timing["forest_only_full_view"])]
    for name in FORMULATIONS:
        rows += [(f"numpy {name} + sklearn predict_proba", py[name]["features_plus_predict_proba"]),
                 (f"  numpy features, {name}", py[name]["features"]),
                 ("  sklearn predict_proba", py[name]["predict_proba"])]
    for name, st in rows:
        print(f"{name:<50}{st['median_us']:>10.2f}{st['p99_us']:>10.2f}")
    print(f"ratio against the faster peer ({best}): median {ratio_median:.0f}x, p99 {ratio_p99:.0f}x "
          f"(target {TARGET_RATIO:.0f}x)")
    print(f"replay: {replay['duration_s']:.1f} s of recording in {replay['best_wall_s'] * 1e3:.1f} ms = "
          f"{replay['realtime_multiple']:.0f}x real time (target {TARGET_REALTIME:.0f}x); "
          f"{replay['ns_per_push']:.0f} ns/push, {replay['ns_per_clock_sample']:.0f} ns/clock sample")
    for name in FORMULATIONS:
        fc, pc = checks[name]["features"], checks[name]["probabilities"]
        print(f"{name}: features max rel diff {fc['max_rel_diff']:.3g}; probabilities differ in "
              f"{pc['differ']} of {N} windows by up to {pc['max_abs_diff']:.3g} "
              f"({pc['cause_float32_cast']} float32 cast, "
              f"{pc['cause_feature_rounding']} feature rounding, {pc['unexplained']} unexplained), "
              f"labels in {pc['differ_labels']}")
    print(f"sklearn on Underfoot's own features: {checks[best]['probabilities']['sklearn_on_underfoot_features_differ']}"
          f" windows differ; smoothing max diff {smooth_max:.2g}")
    Log(f"wrote {outp}")
    for k in ("per_window_median", "replay_realtime_multiple"):
        if not ratios[k]["meets_target"]:
            Log(f"warning: {k} = {ratios[k]['value']:.1f} misses the target {ratios[k]['target']:.0f}")
    if failures:
        Log("OUTPUTS DISAGREE:\n  " + "\n  ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
