#!/usr/bin/python3
"""Impact-pad benchmark (issue 4): Underfoot's random forest against scikit-learn's on the identical feature matrix.

Run with Debian's interpreter (it has numpy and scikit-learn), after a release build of
underfoot_forest_bench_driver:
    /usr/bin/python3 bench/compare_impact_pad.py --features F.csv [--build-dir build/release] \
        [--repeats 3] [--extraction-json E.json] [--out bench/results/impact_pad.json]
    /usr/bin/python3 bench/compare_impact_pad.py --synthetic        # stand-in CSV of the same format
    /usr/bin/python3 bench/compare_impact_pad.py --smoke --out /tmp/impact_pad_smoke.json   # CI, ~10 s

F.csv is `underfoot evaluate --recipe impact_pad --export-features F.csv`: header
`run,terrain,trial,set,impact,group,label` then one column per feature, one row per impact,
label = terrain name, group = run index. --synthetic writes a stand-in of that format
(make_classification, 10 classes, 81 features, groups of 25 consecutive rows with a per-group
offset; to --features if given, else a temporary file) and reads it back through the same reader.

Steps:
  1. grouped split, stratified by label: --test-groups-per-label groups of each label (seeded)
     are the test rows, every other group the training rows;
  2. the training rows, then the test rows, go to a UFDS file (bench/ufds.py) for
     <build-dir>/bench/underfoot_forest_bench_driver --train-rows N (bench/forest_bench_driver.cpp),
     run with threads 1 (plus single-sample latency of the heap-free ForestPredictProba) and 2;
  3. scikit-learn RandomForestClassifier(n_estimators, n_jobs=1 and 2) fit on the same training
     rows, accuracy on the same test rows, and single-sample predict_proba(x.reshape(1, -1))
     latency (n_jobs=1); every fit is repeated --repeats times with seeds seed .. seed+repeats-1
     on both sides: fit time = median, accuracy = mean;
  4. writes JSON (figures, ratios against the targets of issue 4, machine, the CSV's path and
     sha256) and prints a table. --extraction-json merges the CLI's feature-extraction figures
     ({"extraction_us_per_impact": ..., ...}) into "feature_extraction".

Exit status 2 on bad input (CSV, driver missing or failing), 1 when a check fails (the driver saw
other data, or the forest depends on the thread count); a missed speed target is only a warning.
"""
import argparse
import csv
import datetime
import hashlib
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
import sklearn
from sklearn.datasets import make_classification
from sklearn.ensemble import RandomForestClassifier

from bench_common import InputError, LatencyStats, Log, Machine  # bench/bench_common.py
from ufds import WriteUfds  # bench/ufds.py, shared with forest_vs_sklearn.py

META_COLUMNS = ("run", "terrain", "trial", "set", "impact", "group", "label")
TERRAINS = ("wood_board", "foam_mat", "gravel", "rug", "metal_plate", "concrete_block", "dry_mulch",
            "wet_mulch", "dry_poppy_seeds", "wet_poppy_seeds")  # sim::kImpactPadTerrains, label order
# Synthetic stand-in: feature blocks of the impact-pad layout (tactile, acoustic, accelerometer, capacitive).
SYNTHETIC_BLOCKS = (("tactile", 45), ("acoustic", 7), ("accel", 18), ("cap", 11))
IMPACTS_PER_RUN = 25
SETS_PER_TRIAL = 4
FIT_TARGET = 2.0          # sklearn fit time / Underfoot fit time, same thread count
LATENCY_TARGET = 100.0    # sklearn single-sample predict latency / Underfoot's
ACCURACY_POINTS = 1.0     # |Underfoot - sklearn| test accuracy, percentage points

FULL = {"rows": 5000, "trees": 100, "repeats": 3, "test_groups_per_label": 4, "latency_calls": 100_000,
        "sklearn_latency_calls": 200}
SMOKE = {"rows": 1000, "trees": 20, "repeats": 1, "test_groups_per_label": 1, "latency_calls": 5000,
         "sklearn_latency_calls": 20}


# ---------------------------------------------------------------- data
def WriteSyntheticCsv(path, rows, seed):
    """A stand-in for the exported features: same header and row layout, 10 terrains, 81 features."""
    classes = len(TERRAINS)
    if rows <= 0 or rows % (classes * IMPACTS_PER_RUN):
        raise InputError(f"--rows must be a positive multiple of {classes * IMPACTS_PER_RUN} (10 terrains x 25 impacts)")
    dim = sum(n for _, n in SYNTHETIC_BLOCKS)
    # flip_y=0: make_classification gives every class rows / classes rows, so sorting by label
    # gives whole runs of one terrain.
    x, y = make_classification(n_samples=rows, n_features=dim, n_informative=24, n_redundant=12,
                               n_classes=classes, n_clusters_per_class=2, class_sep=2.0, flip_y=0.0,
                               random_state=seed)
    order = np.argsort(y, kind="stable")
    x, y = x[order], y[order]
    groups_per_class = rows // classes // IMPACTS_PER_RUN
    group = np.arange(rows) // IMPACTS_PER_RUN
    rng = np.random.default_rng(seed)
    x += rng.normal(0.0, 0.3, size=(rows // IMPACTS_PER_RUN, dim))[group]  # run-to-run variation
    names = [f"{block}.synthetic{j:02d}" for block, n in SYNTHETIC_BLOCKS for j in range(n)]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(META_COLUMNS) + names)
        for r in range(rows):
            g = int(group[r])
            terrain = int(y[r])
            assert g // groups_per_class == terrain
            within = g % groups_per_class
            trial, set_ = within // SETS_PER_TRIAL, within % SETS_PER_TRIAL
            w.writerow([f"{TERRAINS[terrain]}/trial{trial}/set{set_}", terrain, trial, set_, r % IMPACTS_PER_RUN, g,
                        TERRAINS[terrain]] + [repr(float(v)) for v in x[r]])


def ReadFeaturesCsv(path):
    """The exported feature matrix: X (rows x features, float64), features (names), group (int),
    label (str). Raises InputError naming the file, row and column on anything malformed."""
    try:
        with open(path, newline="") as f:
            r = csv.reader(f)
            header = next(r, None)
            rows = list(r)
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}") from e
    if header is None or tuple(header[:len(META_COLUMNS)]) != META_COLUMNS:
        raise InputError(f"{path}: the header must start with {','.join(META_COLUMNS)}")
    features = header[len(META_COLUMNS):]
    if not features:
        raise InputError(f"{path}: no feature columns after {','.join(META_COLUMNS)}")
    if not rows:
        raise InputError(f"{path}: no rows")
    gi, li = META_COLUMNS.index("group"), META_COLUMNS.index("label")
    x = np.empty((len(rows), len(features)))
    group = np.empty(len(rows), dtype=np.int64)
    label = []
    for i, row in enumerate(rows):
        line = i + 2
        if len(row) != len(header):
            raise InputError(f"{path}:{line}: {len(row)} fields, the header has {len(header)}")
        try:
            group[i] = int(row[gi])
        except ValueError:
            raise InputError(f"{path}:{line}: group '{row[gi]}' is not an integer") from None
        label.append(row[li])
        for j, cell in enumerate(row[len(META_COLUMNS):]):
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{path}:{line}: {features[j]} = '{cell}' is not a finite number")
            x[i, j] = v
    label = np.array(label, dtype=object)
    for g in np.unique(group):
        labels = set(label[group == g])
        if len(labels) != 1:
            raise InputError(f"{path}: group {g} has several labels {sorted(labels)}")
    return {"X": x, "features": features, "group": group, "label": label}


def GroupedSplit(group, label, per_label, seed):
    """Test groups: per_label groups of each label, drawn with numpy's default_rng(seed)."""
    rng = np.random.default_rng(seed)
    test_groups = []
    for name in sorted(set(label)):
        groups = np.unique(group[label == name])
        if len(groups) <= per_label:
            raise InputError(f"label {name} has {len(groups)} groups: cannot hold out {per_label} and train on the rest")
        test_groups += sorted(int(g) for g in rng.choice(groups, size=per_label, replace=False))
    test = np.isin(group, test_groups)
    return np.flatnonzero(~test), np.flatnonzero(test), sorted(test_groups)


def Sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ---------------------------------------------------------------- timing
def TimeSklearn(xtr, ytr, xte, yte, trees, seeds, latency_calls):
    out = {}
    latency_model = None
    for n_jobs in (1, 2):
        fits = []
        for seed in seeds:
            clf = RandomForestClassifier(n_estimators=trees, n_jobs=n_jobs, random_state=seed)
            t0, cpu0 = time.perf_counter(), time.process_time()
            clf.fit(xtr, ytr)
            fit_s, fit_cpu_s = time.perf_counter() - t0, time.process_time() - cpu0
            fits.append({"seed": seed, "fit_s": fit_s, "fit_cpu_s": fit_cpu_s,
                         "accuracy": float(np.mean(clf.predict(xte) == yte))})
            Log(f"  sklearn n_jobs={n_jobs} seed {seed}: fit {fit_s:.3f} s ({fit_cpu_s:.3f} s CPU), "
                f"accuracy {fits[-1]['accuracy']:.4f}")
            if n_jobs == 1 and latency_model is None:
                latency_model = clf
        out[f"n_jobs={n_jobs}"] = {"fits": fits, "median_fit_s": float(np.median([f["fit_s"] for f in fits])),
                                   "mean_accuracy": float(np.mean([f["accuracy"] for f in fits]))}
    rows = [xte[i % len(xte)].reshape(1, -1) for i in range(latency_calls)]
    for r in rows[:10]:
        latency_model.predict_proba(r)  # warm-up
    ns = []
    for r in rows:
        t0 = time.perf_counter_ns()
        latency_model.predict_proba(r)
        ns.append(time.perf_counter_ns() - t0)
    out["predict_latency"] = dict(LatencyStats(ns), model=f"n_jobs=1, seed {seeds[0]}",
                                  call="predict_proba(x.reshape(1, -1))")
    return out


def RunDriver(driver, data, train_rows, trees, threads, max_bins, seed, repeats, latency_calls):
    cmd = [str(driver), str(data), "--train-rows", str(train_rows), "--trees", str(trees), "--threads", str(threads),
           "--max-bins", str(max_bins), "--seed", str(seed), "--repeats", str(repeats)]
    if latency_calls:
        cmd += ["--latency-calls", str(latency_calls)]
    Log("  " + " ".join(cmd))
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"{driver} failed ({p.returncode}): {p.stderr.strip()[-2000:]}")
    out = json.loads(p.stdout)
    fold = out.pop("per_fold")[0]
    out["fits"] = fold["repeats"]
    out["median_fit_s"] = fold["fit_s"]
    out["mean_accuracy"] = fold["accuracy"]
    for f in out["fits"]:
        Log(f"  Underfoot threads={threads} seed {f['seed']}: fit {f['fit_s']:.3f} s ({f['fit_cpu_s']:.3f} s CPU), "
            f"accuracy {f['accuracy']:.4f}")
    return out


# ---------------------------------------------------------------- report
def Ratio(slow, fast, target, what):
    value = slow / fast if fast > 0 else math.inf
    return {"value": value, "target": target, "meets_target": bool(value >= target), "what": what}


def ReadExtraction(path):
    if path is None:
        return {"extraction_us_per_impact": None,
                "note": "measured by the CLI side (underfoot evaluate --recipe impact_pad); merge it with "
                        "--extraction-json F, F holding {\"extraction_us_per_impact\": ..., ...}"}
    try:
        obj = json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: {e}") from e
    if not isinstance(obj, dict) or not isinstance(obj.get("extraction_us_per_impact"), (int, float)):
        raise InputError(f"{path}: expected a JSON object with a number extraction_us_per_impact")
    return dict(obj, source=str(path))


def PrintTable(res):
    d, s, u, r = res["data"], res["sklearn"], res["underfoot"], res["ratios"]
    sp = res["split"]
    print(f"impact-pad forest: {d['rows']} x {d['dim']}, {d['classes']} classes{' (SYNTHETIC stand-in)' if d['synthetic'] else ''}; "
          f"train {sp['train_rows']} rows / {sp['train_groups']} groups, test {sp['test_rows']} rows / "
          f"{len(sp['test_groups'])} groups; {res['params']['trees']} trees, {res['params']['repeats']} repeat(s)")
    rows = [("", "scikit-learn", "Underfoot", "ratio", "target", "met")]

    def Met(x):
        return "yes" if x["meets_target"] else "NO"

    for t, key in ((1, "fit_speedup_1_thread"), (2, "fit_speedup_2_threads")):
        rows.append((f"fit, {t} thread{'s' if t > 1 else ''} (s, median)", f"{s[f'n_jobs={t}']['median_fit_s']:.3f}",
                     f"{u[f'threads={t}']['median_fit_s']:.3f}", f"{r[key]['value']:.1f}x", f"{FIT_TARGET:g}x", Met(r[key])))
    a = r["accuracy_difference_points"]
    rows.append(("test accuracy (mean over seeds)", f"{s['n_jobs=1']['mean_accuracy']:.4f}", f"{u['threads=1']['mean_accuracy']:.4f}",
                 f"{a['value']:+.2f} pt", f"+-{ACCURACY_POINTS:g} pt", Met(a)))
    sl, ul = s["predict_latency"], u["predict_latency"]
    rows.append(("1-sample predict, median (us)", f"{sl['median_us']:.1f}", f"{ul['double']['median_us']:.3f}",
                 f"{r['predict_latency_speedup']['value']:.0f}x", f"{LATENCY_TARGET:g}x", Met(r["predict_latency_speedup"])))
    rows.append(("1-sample predict, p99 (us)", f"{sl['p99_us']:.1f}", f"{ul['double']['p99_us']:.3f}", "", "", ""))
    rows.append(("  float32 model, median (us)", "", f"{ul['float32']['median_us']:.3f}",
                 f"{r['predict_latency_speedup_float32']['value']:.0f}x", f"{LATENCY_TARGET:g}x",
                 Met(r["predict_latency_speedup_float32"])))
    ext = res["feature_extraction"]["extraction_us_per_impact"]
    rows.append(("feature extraction (us/impact)", "", "not merged" if ext is None else f"{ext:.1f}", "", "", ""))
    widths = [max(len(row[i]) for row in rows) for i in range(6)]
    for row in rows:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    print(f"Underfoot per-call latency includes one clock read ({ul['clock_overhead_ns']:.0f} ns); plain loop mean "
          f"{ul['double']['loop_mean_us']:.3f} us (double), {ul['float32']['loop_mean_us']:.3f} us (float32)")


# ---------------------------------------------------------------- main
def Main():
    root = pathlib.Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--features", help="the exported feature CSV (with --synthetic: where to write the stand-in)")
    p.add_argument("--synthetic", action="store_true", help="generate a stand-in CSV of the same format")
    p.add_argument("--smoke", action="store_true", help="small synthetic run for CI: "
                   + ", ".join(f"{k}={v}" for k, v in SMOKE.items()))
    p.add_argument("--rows", type=int, help=f"synthetic rows (default {FULL['rows']})")
    p.add_argument("--build-dir", default=str(root / "build" / "release"))
    p.add_argument("--trees", type=int)
    p.add_argument("--repeats", type=int)
    p.add_argument("--test-groups-per-label", type=int)
    p.add_argument("--latency-calls", type=int, help="Underfoot single-sample calls (default 100000)")
    p.add_argument("--sklearn-latency-calls", type=int, help="scikit-learn single-sample calls (default 200)")
    p.add_argument("--max-bins", type=int, default=256, help="Underfoot histogram bins (0 = exact splits)")
    p.add_argument("--seed", type=int, default=1, help="split seed, and first forest seed on both sides")
    p.add_argument("--extraction-json", help="JSON object from the CLI side with extraction_us_per_impact")
    p.add_argument("--out", help="default bench/results/impact_pad.json (--synthetic: impact_pad_synthetic.json, "
                                 "--smoke: a temporary file)")
    args = p.parse_args()
    if args.smoke:
        args.synthetic = True
    for k, v in (SMOKE if args.smoke else FULL).items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if not args.synthetic and not args.features:
        p.error("--features F.csv is required (or --synthetic / --smoke for a stand-in)")
    if args.repeats < 1 or args.trees < 1 or args.latency_calls < 1 or args.sklearn_latency_calls < 1:
        p.error("--repeats, --trees and the latency call counts must be >= 1")
    if args.out is None:
        args.out = (str(pathlib.Path(tempfile.gettempdir()) / "impact_pad_smoke.json") if args.smoke else
                    str(root / "bench" / "results" / ("impact_pad_synthetic.json" if args.synthetic else "impact_pad.json")))
    driver = pathlib.Path(args.build_dir) / "bench" / "underfoot_forest_bench_driver"
    if not driver.is_file():
        Log(f"error: {driver} not found (cmake --build <build-dir> --target underfoot_forest_bench_driver)")
        return 2

    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="impact_pad_bench_") as tmp:
        tmp = pathlib.Path(tmp)
        csv_path = pathlib.Path(args.features) if args.features else tmp / "impact_pad_synthetic.csv"
        try:
            extraction = ReadExtraction(args.extraction_json)
            if args.synthetic:
                Log(f"writing a synthetic stand-in ({args.rows} rows) to {csv_path}")
                WriteSyntheticCsv(csv_path, args.rows, args.seed)
            data = ReadFeaturesCsv(csv_path)
            class_names = sorted(set(data["label"]))
            y = np.searchsorted(class_names, data["label"]).astype(np.int32)
            x = data["X"]
            train_idx, test_idx, test_groups = GroupedSplit(data["group"], data["label"], args.test_groups_per_label,
                                                            args.seed)
            if x.shape[1] != 81 and not args.synthetic:
                Log(f"note: {x.shape[1]} features, issue 4 has 81")
            xtr, ytr, xte, yte = x[train_idx], y[train_idx], x[test_idx], y[test_idx]
            ufds = tmp / "impact_pad.ufds"
            WriteUfds(ufds, np.vstack([xtr, xte]), np.concatenate([ytr, yte]), len(class_names))
            seeds = [args.seed + r for r in range(args.repeats)]
            Log("Underfoot (driver):")
            underfoot = {f"threads={t}": RunDriver(driver, ufds, len(train_idx), args.trees, t, args.max_bins, args.seed,
                                                   args.repeats, args.latency_calls if t == 1 else 0)
                         for t in (1, 2)}
        except InputError as e:
            Log(f"error: {e}")
            return 2
        sha = Sha256(csv_path)
    Log("scikit-learn:")
    sk = TimeSklearn(xtr, ytr, xte, yte, args.trees, seeds, args.sklearn_latency_calls)
    load_end = os.getloadavg()

    problems = []
    u1, u2 = underfoot["threads=1"], underfoot["threads=2"]
    for u in (u1, u2):
        if (u["rows"], u["dim"], u["num_classes"], u["train_rows"]) != (len(y), x.shape[1], len(class_names), len(train_idx)):
            problems.append(f"the driver read {u['rows']} x {u['dim']}, {u['num_classes']} classes, "
                            f"{u['train_rows']} training rows: not the data written")
    for a, b in zip(u1["fits"], u2["fits"]):
        if a["forest_hash"] != b["forest_hash"] or a["accuracy"] != b["accuracy"]:
            problems.append(f"seed {a['seed']}: the forest differs between 1 and 2 threads")
    for side in (sk["n_jobs=1"], sk["n_jobs=2"], u1, u2):
        side["median_cpu_per_wall"] = float(np.median([f["fit_cpu_s"] / f["fit_s"] for f in side["fits"]]))
    latency = u1.pop("latency")
    underfoot["predict_latency"] = latency
    underfoot["driver"] = str(driver)
    acc_diff = 100.0 * (u1["mean_accuracy"] - sk["n_jobs=1"]["mean_accuracy"])
    ratios = {
        "fit_speedup_1_thread": Ratio(sk["n_jobs=1"]["median_fit_s"], u1["median_fit_s"], FIT_TARGET,
                                      "sklearn fit s (n_jobs=1) / Underfoot fit s (threads=1), medians"),
        "fit_speedup_2_threads": Ratio(sk["n_jobs=2"]["median_fit_s"], u2["median_fit_s"], FIT_TARGET,
                                       "sklearn fit s (n_jobs=2) / Underfoot fit s (threads=2), medians"),
        "predict_latency_speedup": Ratio(sk["predict_latency"]["median_us"], latency["double"]["median_us"],
                                         LATENCY_TARGET, "sklearn predict_proba median us / Underfoot "
                                         "ForestPredictProba median us (double model), one sample"),
        "predict_latency_speedup_float32": Ratio(sk["predict_latency"]["median_us"], latency["float32"]["median_us"],
                                                 LATENCY_TARGET, "the same against the float32 model"),
        "accuracy_difference_points": {"value": acc_diff, "target_abs": ACCURACY_POINTS,
                                       "meets_target": bool(abs(acc_diff) <= ACCURACY_POINTS),
                                       "what": "100 x (Underfoot - sklearn) test accuracy, each the mean over the seeds"},
    }
    result = {
        "generated_by": "bench/compare_impact_pad.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": [pathlib.Path(sys.argv[0]).name] + sys.argv[1:],
        "smoke": args.smoke,
        "data": {"csv": str(csv_path.resolve()) if args.features else None, "csv_sha256": sha,
                 "synthetic": args.synthetic, "rows": int(x.shape[0]), "dim": int(x.shape[1]),
                 "classes": len(class_names), "class_names": class_names,
                 "groups": int(np.unique(data["group"]).size), "feature_names": data["features"]},
        "split": {"seed": args.seed, "test_groups_per_label": args.test_groups_per_label,
                  "train_groups": int(np.unique(data["group"][train_idx]).size), "test_groups": test_groups,
                  "train_rows": int(len(train_idx)), "test_rows": int(len(test_idx))},
        "params": {"trees": args.trees, "repeats": args.repeats, "seeds": seeds, "max_features": "sqrt",
                   "underfoot_max_bins": args.max_bins, "latency_calls": args.latency_calls,
                   "sklearn_latency_calls": args.sklearn_latency_calls},
        "machine": dict(Machine(sklearn=sklearn.__version__), compiler=u1.get("compiler"), loadavg_start=list(load_start),
                        loadavg_end=list(load_end)),
        "sklearn": sk,
        "underfoot": underfoot,
        "ratios": ratios,
        "feature_extraction": extraction,
        "problems": problems,
    }
    if args.synthetic and not args.features:
        result["data"]["note"] = "synthetic stand-in written to a temporary file; sha256 of that file"
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    PrintTable(result)
    for name, r in ratios.items():
        if not r["meets_target"]:
            print(f"WARNING: {name} = {r['value']:.2f} misses its target")
    busy = {k: v["median_cpu_per_wall"] for k, v in (("sklearn", sk["n_jobs=2"]), ("Underfoot", u2))}
    if min(busy.values()) < 1.5:
        print(f"WARNING: the 2-thread fits got {busy['sklearn']:.2f} (sklearn) and {busy['Underfoot']:.2f} (Underfoot) "
              f"CPU seconds per second, not ~2: the machine was busy (load average {load_start[0]:.2f} at the start), "
              "so the 2-thread figures are not representative")
    print(f"wrote {out}")
    if problems:
        for msg in problems:
            Log("check failed: " + msg)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(Main())
