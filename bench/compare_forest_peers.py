#!/usr/bin/python3
"""Forest inference side by side with the peer an embedded user would pick (issue 26): the very same
scikit-learn forest run by Underfoot (ForestPredictProba, FastForest and the forest as code written by
train::ForestCode: underfoot_code is its label of a float query, as emlearn inline float returns,
underfoot_code_proba the label and probabilities, underfoot_code_double the same on double queries),
emlearn 0.23.2's generated C
(inline float, inline int16, loadable int16) and scikit-learn itself, single-row latency in one run,
with the agreement of the labels.

    /usr/bin/python3 bench/compare_forest_peers.py [--build-dir build/release] [--features F.csv]
        [--out bench/results/forest_peers.json] [--calls 100000] [--quick]

emlearn is read from ../shared/peers (--peers, or UNDERFOOT_PEERS): it is imported and its headers
compiled here, never copied into the repository; without it the script says so and exits 77 (skip).

Data: the impact-pad quick features (`underfoot evaluate --recipe impact_pad --quick --export-features`,
run here unless --features is given; 2000 impacts, 81 features, 10 terrains) split by group as
bench/compare_impact_pad.py does (4 runs of each terrain held out: 1600 training rows, 400 test rows,
in file order). emlearn's int16 code needs integer features, so every feature is quantised as
emlearn's own recipe does (standardised on the training rows, then scaled to int16): q = round(32000
(x - mean) / max|x - mean|), clipped to int16; scikit-learn fits on q, and every peer sees the same
integer values (as float64, float32 or int16).

Forests (scikit-learn RandomForestClassifier, max_features sqrt, seed 1): 100 trees at full depth,
and 10 trees of depth 10. bench/sklearn_forest.py converts each into an Underfoot forest (the same
splits; a check below proves it), and bench/forest_peers_harness.cpp, compiled here with the C emlearn
generates for that forest (and, built once before, writing Underfoot's code for it), times every C/C++ variant in one process with one timing loop (each call
timed on its own with steady_clock; the clock's cost is subtracted in "median_net_us"; all translation
units built with the same flags, printed in the JSON).

Checks (exit status 1 on a failure): Underfoot's forest gives exactly the hard vote of scikit-learn's
own leaves (clf.apply) on every test row (labels and probabilities), FastForest gives exactly
ForestPredictProba's labels and probabilities, and so does the forest code (double queries; float
queries: the float32 forest's, every entry point). Reported, not checked: the agreement of each peer's
labels with Underfoot's and with scikit-learn's predict (emlearn writes float thresholds with 6
decimals and tests `<`, its int16 code truncates thresholds; scikit-learn's predict is a soft vote,
equal to the hard vote when leaves are pure, i.e. at full depth).

--quick: a synthetic stand-in (10 classes, 81 features, 500 rows), small forests, few calls: checks
the agreement, not the speed (CI, scripts/test.sh).
"""
import argparse
import datetime
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import sklearn
from sklearn.ensemble import RandomForestClassifier

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_common import InputError, LatencyStats, Log, Machine  # noqa: E402
from compare_impact_pad import GroupedSplit, ReadFeaturesCsv, WriteSyntheticCsv  # noqa: E402
from sklearn_forest import ForestFromSklearn, HardVotes, WriteUfrf  # noqa: E402
from ufds import WriteUfds  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
FULL_FORESTS = (("100 trees, full depth", 100, None), ("10 trees, depth 10", 10, 10))
QUICK_FORESTS = (("10 trees, full depth", 10, None), ("5 trees, depth 5", 5, 5))
TARGET = 0.5  # Underfoot's median single-row latency / emlearn inline float's, at most
CFLAGS = ["-O3", "-march=native", "-fno-math-errno", "-ffp-contract=off"]
# The instruction counts: a build without -march=native (valgrind has no AVX-512), as the firmware's
# host build (preset firmware-host: Release, the project's flags).
HOST_FLAGS = ["-O3", "-fno-math-errno", "-ffp-contract=off"]
M4_FLAGS = ["-Os", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-ffunction-sections",
            "-fdata-sections"]
VARIANTS = ("underfoot_forest", "underfoot_fast_forest", "underfoot_code", "underfoot_code_proba",
            "emlearn_inline_float", "emlearn_inline_int16", "emlearn_loadable_int16")


def Callgrind(exe, forest, test, rows, tmp):
    """Instructions per prediction of each variant: callgrind's total for one prediction of every test
    row, less the total of a run that predicts nothing, over the rows. None without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    totals = {}
    for name in ("none",) + VARIANTS:
        out = tmp / f"callgrind.{name}.out"
        p = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), str(forest),
                            str(test), "--only", name], capture_output=True, text=True)
        if p.returncode != 0:
            raise InputError(f"callgrind run of {name} failed: {p.stderr[-2000:]}")
        totals[name] = next(int(ln.split()[1]) for ln in out.read_text().splitlines()
                            if ln.startswith("summary:") or ln.startswith("totals:"))
    return {name: (totals[name] - totals["none"]) / rows for name in VARIANTS}


def FastForestSource(forest):
    """The forest's FastForest arrays as a C++ source for the Cortex-M4 (scikit-learn's node order is
    already FastForest's: depth first, left child next), with the predict function a firmware calls."""
    thr, feat, right, value, roots = (forest["threshold"], forest["feature"], forest["right"], forest["value"],
                                      forest["tree_roots"])
    dim = forest["dim"]
    nodes, offsets = [], []
    for t, root in enumerate(roots):
        end = roots[t + 1] if t + 1 < len(roots) else thr.size
        offsets.append(int(root))
        for i in range(int(root), int(end)):
            local = i - int(root)
            if feat[i] < 0:
                nodes.append(f"{{0.0f, {dim}, {local}}}")
            else:
                nodes.append(f"{{{float(np.float32(thr[i])).hex()}f, {int(feat[i])}, {int(right[i]) - int(root)}}}")
    return ("#include \"underfoot/models/fast_forest.hpp\"\nusing namespace underfoot::models;\n"
            f"static const FastForestNode kNodes[] = {{{','.join(nodes)}}};\n"
            f"static const std::uint8_t kClass[] = {{{','.join(str(int(v)) for v in value)}}};\n"
            f"static const std::uint32_t kOffset[] = {{{','.join(map(str, offsets))}}};\n"
            "extern \"C\" int uf_fast_forest_predict(const float* x, float* proba) {\n"
            f"  const FastForestView f{{kNodes, kClass, kOffset, {dim}, {forest['num_classes']}}};\n"
            f"  return FastForestPredictProba<float>(f, std::span<const float>(x, {dim}), "
            f"std::span<float>(proba, {forest['num_classes']}));\n}}\n")


def CortexM4Flash(peers, forest, emlearn_sources, tmp):
    """Flash (text + data + rodata, arm-none-eabi-size) of each forest for a Cortex-M4F (-Os), code and
    tables: emlearn's three generated files, and Underfoot's FastForest as a constexpr-table source.
    The bytes of the tables alone for Underfoot's layouts are given too. None without the toolchain."""
    if shutil.which("arm-none-eabi-gcc") is None:
        return None
    out = {}

    def Size(obj):
        p = subprocess.run(["arm-none-eabi-size", "-A", str(obj)], capture_output=True, text=True, check=True)
        total = 0
        for ln in p.stdout.splitlines():
            parts = ln.split()
            if len(parts) >= 2 and (parts[0].startswith(".text") or parts[0].startswith(".rodata")
                                    or parts[0].startswith(".data")):
                total += int(parts[1])
        return total

    for src, name in zip(emlearn_sources, ("emlearn_inline_float", "emlearn_inline_int16", "emlearn_loadable_int16")):
        obj = tmp / (src.stem + ".m4.o")
        subprocess.run(["arm-none-eabi-gcc", "-std=c99", *M4_FLAGS, "-I", str(peers / "emlearn"), "-c", str(src),
                        "-o", str(obj)], check=True, capture_output=True)
        out[name] = Size(obj)
    src = tmp / "uf_fast_forest.cpp"
    src.write_text(FastForestSource(forest))
    obj = tmp / "uf_fast_forest.m4.o"
    p = subprocess.run(["arm-none-eabi-g++", "-std=c++20", *M4_FLAGS, "-fno-exceptions", "-fno-rtti", "-DNDEBUG",
                        f"-I{ROOT / 'src' / 'core' / 'include'}", f"-I{ROOT / 'src' / 'models' / 'include'}", "-c",
                        str(src), "-o", str(obj)], capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"Cortex-M4 build of the FastForest source failed: {p.stderr[-2000:]}")
    out["underfoot_fast_forest"] = Size(obj)
    src = tmp / "uf_code_m4.cpp"
    src.write_text(f'#include "{tmp / "uf_code.hpp"}"\n'
                   'extern "C" int uf_code_predict(const float* x, float* proba) {\n'
                   '  return uf_code::PredictProba(x, proba);\n}\n')
    obj = tmp / "uf_code.m4.o"
    p = subprocess.run(["arm-none-eabi-g++", "-std=c++20", *M4_FLAGS, "-fno-exceptions", "-fno-rtti", "-DNDEBUG", "-c",
                        str(src), "-o", str(obj)], capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"Cortex-M4 build of the forest code failed: {p.stderr[-2000:]}")
    out["underfoot_code"] = Size(obj)
    n = int(forest["threshold"].size)
    internal = int(np.sum(forest["feature"] >= 0))
    trees = int(forest["tree_roots"].size)
    out["tables_only"] = {"underfoot_forest_f32": n * 20 + trees * 4, "underfoot_compact_forest_f32": internal * 12
                          + trees * 6, "underfoot_fast_forest": n * 9 + trees * 4}
    return out


def Quantise(xtr, x):
    mean = xtr.mean(axis=0)
    span = np.abs(xtr - mean).max(axis=0)
    span[span == 0] = 1.0
    return np.clip(np.rint(32000.0 * (x - mean) / span), -32768, 32767)


def Emlearn(peers):
    sys.path.insert(0, str(peers))
    import emlearn  # noqa: E402  (../shared/peers, not the repository)
    return emlearn


def WriteEmlearnSources(emlearn, clf, tmp):
    """The three emlearn variants as C files (names eml_inline_float, eml_inline_int16, eml_loadable)."""
    files = []
    for name, method, dtype in (("eml_inline_float", "inline", "float"), ("eml_inline_int16", "inline", "int16_t"),
                                ("eml_loadable", "loadable", "int16_t")):
        code = emlearn.convert(clf, method=method, dtype=dtype).save(name=name, format="c")
        path = tmp / f"{name}.c"
        # The generated functions are external; the file also defines static helpers of its own.
        path.write_text(code)
        files.append(path)
    return files


def Compile(peers, build_dir, sources, tmp, flags=None, name="forest_peers_harness", code=None):
    """The harness with emlearn's sources and, if given, the forest code header (train::ForestCode)."""
    flags = CFLAGS if flags is None else flags
    exe = tmp / name
    objs = []
    for src in sources:
        obj = tmp / (src.stem + f".{name}.o")
        cmd = ["gcc", "-std=c99", *flags, "-I", str(peers / "emlearn"), "-c", str(src), "-o", str(obj)]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        objs.append(obj)
    includes = [f"-I{ROOT / 'src' / layer / 'include'}" for layer in ("core", "models")]
    lib = pathlib.Path(build_dir) / "libunderfoot_models_train.a"
    if not lib.is_file():
        raise InputError(f"{lib} not found (build {build_dir} first)")
    with_code = [f'-DUNDERFOOT_FOREST_CODE="{code}"'] if code is not None else []
    cmd = ["g++", "-std=c++20", *flags, "-DNDEBUG", "-DUNDERFOOT_WITH_EMLEARN", *with_code, *includes,
           str(ROOT / "bench" / "forest_peers_harness.cpp"), *map(str, objs), str(lib), "-lfmt", "-o", str(exe)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"compiling the harness failed: {p.stderr[-3000:]}")
    return exe


def SklearnLatency(clf, xte, calls):
    rows = [xte[i % len(xte)].reshape(1, -1) for i in range(calls)]
    for r in rows[:10]:
        clf.predict_proba(r)
    ns = []
    for r in rows:
        t0 = time.perf_counter_ns()
        clf.predict_proba(r)
        ns.append(time.perf_counter_ns() - t0)
    return LatencyStats(ns)


def RunForest(args, emlearn, peers, title, trees, depth, xtr, ytr, xte, yte, tmp, problems):
    Log(f"{title}: fitting scikit-learn")
    clf = RandomForestClassifier(n_estimators=trees, max_depth=depth, max_features="sqrt", random_state=args.seed,
                                 n_jobs=1).fit(xtr, ytr)
    forest = ForestFromSklearn(clf)
    sub = tmp / f"forest{trees}_{depth}"
    sub.mkdir()
    WriteUfrf(sub / "forest.ufrf", forest)
    WriteUfds(sub / "test.ufds", xte, yte, forest["num_classes"])
    Log(f"{title}: emlearn C and the harness")
    emlearn_sources = WriteEmlearnSources(emlearn, clf, sub)
    # Underfoot's forest as code: the harness writes it (train::ForestCode), then is built again with it.
    writer = Compile(peers, args.build_dir, emlearn_sources, sub, name="forest_code_writer")
    code = sub / "uf_code.hpp"
    subprocess.run([str(writer), str(sub / "forest.ufrf"), "--write-code", str(code)], check=True, capture_output=True)
    exe = Compile(peers, args.build_dir, emlearn_sources, sub, code=code)
    p = subprocess.run([str(exe), str(sub / "forest.ufrf"), str(sub / "test.ufds"), str(args.calls)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"harness failed: {p.stderr[-2000:]}")
    h = json.loads(p.stdout)
    v = h["variants"]

    votes = HardVotes(clf, forest, xte)
    want_proba = votes / float(trees)
    want_labels = np.argmax(votes, axis=1)
    uf = np.array(v["underfoot_forest"]["proba"]).reshape(want_proba.shape)
    if not np.array_equal(uf, want_proba) or not np.array_equal(v["underfoot_forest"]["labels"], want_labels):
        problems.append(f"{title}: Underfoot's forest is not scikit-learn's hard vote on every test row")
    ff = np.array(v["underfoot_fast_forest"]["proba"]).reshape(want_proba.shape)
    if not np.array_equal(ff, uf) or v["underfoot_fast_forest"]["labels"] != v["underfoot_forest"]["labels"]:
        problems.append(f"{title}: FastForest differs from ForestPredictProba")
    cd = np.array(v["underfoot_code_double"]["proba"]).reshape(want_proba.shape)
    if not np.array_equal(cd, uf):
        problems.append(f"{title}: the forest code's probabilities (double queries) differ from ForestPredictProba's")
    cf = np.array(v["underfoot_code"]["proba"]).reshape(want_proba.shape)
    if not np.array_equal(cf, np.array(v["underfoot_code"].pop("proba_float32_forest")).reshape(want_proba.shape)):
        problems.append(f"{title}: the forest code's probabilities (float queries) differ from the float32 forest's")
    if not v["underfoot_code"].pop("entry_points_agree"):
        problems.append(f"{title}: the forest code's entry points disagree with ForestPredictProba")
    for name in ("underfoot_forest", "underfoot_fast_forest", "underfoot_code", "underfoot_code_double"):
        v[name].pop("proba")

    sk_pred = clf.predict(xte)
    ours = np.array(v["underfoot_forest"]["labels"])
    result = {"title": title, "trees": trees, "max_depth": depth, "nodes": h["nodes"],
              "leaf_depth_mean": float(np.mean([e.tree_.compute_node_depths()[e.tree_.children_left == -1].mean()
                                                 for e in clf.estimators_])) if hasattr(
                                                     clf.estimators_[0].tree_, "compute_node_depths") else None,
              "max_tree_depth": int(max(e.tree_.max_depth for e in clf.estimators_)),
              "clock_overhead_ns": h["clock_overhead_ns"], "calls": h["calls"], "variants": {}}
    for name, r in v.items():
        labels = np.array(r.pop("labels"))
        r["agrees_with_underfoot"] = float(np.mean(labels == ours))
        r["agrees_with_sklearn_predict"] = float(np.mean(labels == sk_pred))
        r["accuracy"] = float(np.mean(labels == yte))
        result["variants"][name] = r
    if not args.quick:
        Log(f"{title}: instructions per prediction (callgrind) and Cortex-M4 flash")
        host_exe = Compile(peers, args.build_dir, emlearn_sources, sub, HOST_FLAGS, "forest_peers_harness_host", code)
        result["instructions_per_prediction"] = Callgrind(host_exe, sub / "forest.ufrf", sub / "test.ufds",
                                                          len(yte), sub)
        result["cortex_m4_flash_bytes"] = CortexM4Flash(peers, forest, emlearn_sources, sub)
        Log(f"{title}: scikit-learn latency")
        sk = SklearnLatency(clf, xte, args.sklearn_calls)
        sk["agrees_with_underfoot"] = float(np.mean(sk_pred == ours))
        sk["agrees_with_sklearn_predict"] = 1.0
        sk["accuracy"] = float(np.mean(sk_pred == yte))
        sk["call"] = "predict_proba(x.reshape(1, -1))"
        result["variants"]["sklearn"] = sk
        ref = v["emlearn_inline_float"]["median_net_us"]
        fast = v["underfoot_fast_forest"]["median_net_us"]
        result["fast_forest_over_emlearn_inline_float"] = fast / ref if ref > 0 else None
        # Like with like: emlearn inline float returns the hard vote's label of a float query; so does
        # underfoot_code (Predict). The medians are quantised by the clock (about 10 ns steps here), so
        # the plain loop's mean (back-to-back calls) is given beside them.
        code = v["underfoot_code"]["median_net_us"]
        result["code_over_emlearn_inline_float"] = code / ref if ref > 0 else None
        result["code_over_emlearn_inline_float_loop_mean"] = (v["underfoot_code"]["loop_mean_us"] /
                                                              v["emlearn_inline_float"]["loop_mean_us"])
        result["target_met"] = bool(ref > 0 and min(fast, code) <= TARGET * ref)
    return result


def PrintTable(res):
    for f in res["forests"]:
        print(f"\n{f['title']} ({f['nodes']} nodes, deepest tree {f['max_tree_depth']}; "
              f"clock {f['clock_overhead_ns']:.1f} ns subtracted in 'net')")
        print(f"{'variant':28s} {'median us':>10s} {'net us':>8s} {'p99 us':>8s} {'loop us':>8s} "
              f"{'=Underfoot':>10s} {'=sklearn':>9s}")
        for name, r in f["variants"].items():
            print(f"{name:28s} {r['median_us']:10.4f} {r.get('median_net_us', r['median_us']):8.4f} "
                  f"{r['p99_us']:8.4f} {r.get('loop_mean_us', float('nan')):8.4f} "
                  f"{r['agrees_with_underfoot']:10.4f} {r['agrees_with_sklearn_predict']:9.4f}")
        if f.get("instructions_per_prediction"):
            print("instructions per prediction (callgrind, host build): " + ", ".join(
                f"{k} {v:.0f}" for k, v in f["instructions_per_prediction"].items()))
        if f.get("cortex_m4_flash_bytes"):
            m4 = dict(f["cortex_m4_flash_bytes"])
            tables = m4.pop("tables_only")
            print("Cortex-M4 flash, code + tables (B): " + ", ".join(f"{k} {v}" for k, v in m4.items()))
            print("tables only (B): " + ", ".join(f"{k} {v}" for k, v in tables.items()))
        if "fast_forest_over_emlearn_inline_float" in f:
            print(f"FastForest / emlearn inline float (net medians): {f['fast_forest_over_emlearn_inline_float']:.3f}; "
                  f"forest code / emlearn inline float: {f['code_over_emlearn_inline_float']:.3f} (net medians), "
                  f"{f['code_over_emlearn_inline_float_loop_mean']:.3f} (loop means) "
                  f"(target <= {TARGET}: {'met' if f['target_met'] else 'NOT met'})")


def Main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build-dir", default=str(ROOT / "build" / "release"))
    p.add_argument("--features", help="impact-pad feature CSV (default: exported here by the CLI, --quick mode)")
    p.add_argument("--peers", default=os.environ.get("UNDERFOOT_PEERS", str(ROOT.parent / "shared" / "peers")))
    p.add_argument("--out", help="default bench/results/forest_peers.json (--quick: none)")
    p.add_argument("--calls", type=int, help="single-row calls per variant (default 100000, --quick 2000)")
    p.add_argument("--sklearn-calls", type=int, default=300)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--quick", action="store_true", help="synthetic data, small forests: agreement only")
    args = p.parse_args()
    if args.calls is None:
        args.calls = 2000 if args.quick else 100_000
    peers = pathlib.Path(args.peers).resolve()
    if not (peers / "emlearn" / "eml_trees.h").is_file():
        Log(f"skip: emlearn not found in {peers} (--peers or UNDERFOOT_PEERS)")
        return 77
    emlearn = Emlearn(peers)
    start = time.time()
    load_start = os.getloadavg()
    problems = []
    with tempfile.TemporaryDirectory(prefix="forest_peers_") as tmp:
        tmp = pathlib.Path(tmp)
        try:
            if args.quick:
                csv_path = tmp / "synthetic.csv"
                WriteSyntheticCsv(csv_path, 500, args.seed)
                per_label = 1
            elif args.features:
                csv_path = pathlib.Path(args.features)
                per_label = 4
            else:
                csv_path = tmp / "impact_pad_quick.csv"
                cli = pathlib.Path(args.build_dir).resolve() / "underfoot"
                Log(f"exporting the impact-pad quick features with {cli}")
                subprocess.run([str(cli), "evaluate", "--recipe", "impact_pad", "--quick", "--export-features",
                                str(csv_path), "--json", str(tmp / "eval.json"), "--html", str(tmp / "eval.html")],
                               check=True, capture_output=True, cwd=tmp)
                per_label = 4
            data = ReadFeaturesCsv(csv_path)
            names = sorted(set(data["label"]))
            y = np.searchsorted(names, data["label"]).astype(np.int32)
            tr, te, _ = GroupedSplit(data["group"], data["label"], per_label, args.seed)
            xq = Quantise(data["X"][tr], data["X"])
            xtr, ytr, xte, yte = xq[tr], y[tr], xq[te], y[te]
            Log(f"{len(tr)} training rows, {len(te)} test rows, {xq.shape[1]} features, {len(names)} classes")
            forests = [RunForest(args, emlearn, peers, title, trees, depth, xtr, ytr, xte, yte, tmp, problems)
                       for title, trees, depth in (QUICK_FORESTS if args.quick else FULL_FORESTS)]
        except (InputError, subprocess.CalledProcessError) as e:
            Log(f"error: {e}")
            return 2
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    res = {"generated_by": "bench/compare_forest_peers.py", "date": datetime.datetime.now(
        datetime.timezone.utc).isoformat(timespec="seconds"), "quick": args.quick,
        "machine": Machine(sklearn=sklearn.__version__, emlearn=(peers / "emlearn" / "VERSION.txt").read_text().strip()
                           if (peers / "emlearn" / "VERSION.txt").is_file() else "?"),
        "lscpu_model": next((ln.split(":", 1)[1].strip() for ln in lscpu.splitlines() if ln.startswith("Model name")), ""),
        "flags": CFLAGS, "load_average_start": load_start, "load_average_end": os.getloadavg(),
        "data": {"features": "synthetic stand-in" if args.quick else str(args.features or "impact-pad --quick export"),
                 "train_rows": int(len(tr)), "test_rows": int(len(te)), "dim": int(xq.shape[1]),
                 "classes": len(names), "quantised": "round(32000 (x - mean) / max|x - mean|), int16"},
        "forests": forests, "problems": problems, "wall_s": time.time() - start}
    out = pathlib.Path(args.out) if args.out else (None if args.quick else ROOT / "bench" / "results" /
                                                    "forest_peers.json")
    PrintTable(res)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=1) + "\n")
        print(f"wrote {out} ({res['wall_s']:.1f} s)")
    for msg in problems:
        Log("check failed: " + msg)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(Main())
