#!/usr/bin/python3
"""Side-by-side benchmark of Underfoot's foot-force descriptors and kNN against numpy / scikit-learn.

Run with Debian's interpreter (it has numpy and scikit-learn), after a release build:
    /usr/bin/python3 bench/compare_foot_force.py --build-dir build/release \
        [--out bench/results/foot_force.json] [--quick]

Both sides get identical data (seeded numpy), which is written to a binary file that
<build-dir>/bench/underfoot_bench_peer times with std::chrono. The script checks that the C++
outputs equal numpy's and scikit-learn's (exit status 1 on any mismatch: that is a bug), then
writes timings and speed-up ratios. A missed speed target only prints a warning.
"""
import argparse
import datetime
import json
import math
import os
import pathlib
import platform
import shutil
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np
import sklearn
from numpy.lib.stride_tricks import sliding_window_view
from sklearn.neighbors import KNeighborsClassifier

SEED = 38
WINDOW = 38
ADC_MAX = 1023
DIM = 40
TRAIN_ROWS = 750
NUM_CLASSES = 5
DESCRIPTOR_TARGET = 5.0
DESCRIPTOR_KERNEL_TARGET = 20.0  # issue 26: FootForceDescriptorBlock against numpy's cumsum
KNN_TARGET = 100.0
REL_TOL = 1e-9
OPENBLAS_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
NAMES = ("rms", "mav", "var", "wl")


# ---------------------------------------------------------------- data
def MakeSamples(rng, n):
    """A 10-bit ADC-like foot-force stream: stance/swing cycles with noise, integers in 0..1023."""
    t = np.arange(n, dtype=np.float64)
    period = 95.0 + 10.0 * np.sin(t / 5000.0)  # gait period drifts a little
    phase = 2.0 * np.pi * t / period
    stance = np.clip(np.sin(phase), 0.0, None) ** 1.5
    level = 600.0 + 200.0 * rng.standard_normal() * 0.1
    signal = 40.0 + level * stance + rng.normal(0.0, 25.0, size=n)
    return np.clip(np.rint(signal), 0, ADC_MAX).astype(np.float64)


def MakeKnnData(rng, num_queries):
    centres = rng.normal(0.0, 1.0, size=(NUM_CLASSES, DIM))
    train_y = rng.integers(0, NUM_CLASSES, size=TRAIN_ROWS).astype(np.int32)
    train_x = centres[train_y] + rng.normal(0.0, 1.5, size=(TRAIN_ROWS, DIM))
    query_y = rng.integers(0, NUM_CLASSES, size=num_queries)
    queries = centres[query_y] + rng.normal(0.0, 1.5, size=(num_queries, DIM))
    # One reference pattern per class (the class mean), as in online recognition with k = 1.
    ref_x = np.vstack([train_x[train_y == c].mean(axis=0) for c in range(NUM_CLASSES)])
    ref_y = np.arange(NUM_CLASSES, dtype=np.int32)
    # Values exactly representable in float32, so the float64 and float32 model paths and
    # scikit-learn all see the same numbers; only the arithmetic precision differs.
    as32 = lambda a: a.astype(np.float32).astype(np.float64)  # noqa: E731
    return as32(train_x), train_y, as32(queries), as32(ref_x), ref_y


def MinBoundaryGap(train_x, queries, k):
    """Smallest |d_k - d_{k+1}| over queries (exact difference-based distances)."""
    gaps = []
    for q in queries:
        d = np.sort(np.sqrt(((train_x - q) ** 2).sum(axis=1)))
        if len(d) > k:
            gaps.append(d[k] - d[k - 1])
    return float(min(gaps)) if gaps else math.inf


def WriteDataFile(path, samples, window, knn, repetitions, check_indices):
    train_x, train_y, queries, ref_x, ref_y = knn
    with open(path, "wb") as f:
        f.write(b"UFBENCH1")
        f.write(struct.pack("<9Q", samples.size, window, train_x.shape[0], DIM, NUM_CLASSES,
                            queries.shape[0], ref_x.shape[0], repetitions, check_indices.size))
        for arr, dtype in ((samples, "<f8"), (train_x, "<f8"), (train_y, "<i4"), (queries, "<f8"),
                           (ref_x, "<f8"), (ref_y, "<i4"), (check_indices, "<u8")):
            f.write(np.ascontiguousarray(arr, dtype=dtype).tobytes())


# ---------------------------------------------------------------- numpy descriptors
def _Finish(s2, sa, wl, n):
    """Descriptors from the windowed sums; the first n-1 samples divide by the samples so far."""
    m = s2.size
    h = min(n - 1, m)
    head = np.arange(1, h + 1, dtype=np.float64)
    rms = np.empty(m)
    mav = np.empty(m)
    var = np.empty(m)
    rms[:h] = s2[:h] / head
    np.divide(s2[h:], float(n), out=rms[h:])
    np.sqrt(rms, out=rms)
    mav[:h] = sa[:h] / head
    np.divide(sa[h:], float(n), out=mav[h:])
    var[:1] = 0.0
    var[1:h] = s2[1:h] / (head[1:] - 1.0)
    if n > 1:
        np.divide(s2[h:], float(n - 1), out=var[h:])
    else:
        var[h:] = 0.0
    return rms, mav, var, wl


def _Windowed(v, span):
    """Sum of the last `span` values of v ending at each index (fewer at the start)."""
    cs = np.cumsum(v)
    out = np.empty_like(cs)
    out[:span] = cs[:span]
    np.subtract(cs[span:], cs[:-span], out=out[span:])
    return out


def DescriptorsCumsum(x, n):
    """All four descriptors via cumulative sums of x^2, |x|, |diff x| and windowed differences."""
    m = x.size
    s2 = _Windowed(np.square(x), n)
    sa = _Windowed(np.abs(x), n)
    wl = np.zeros(m)
    if n > 1 and m > 1:
        wl[1:] = _Windowed(np.abs(np.diff(x)), n - 1)
    return _Finish(s2, sa, wl, n)


def DescriptorsSlidingView(x, n):
    """All four descriptors via sliding_window_view sums (O(N) per sample), head via cumsum."""
    m = x.size
    ax = np.abs(x)
    ad = np.abs(np.diff(x))
    s2 = np.empty(m)
    sa = np.empty(m)
    wl = np.zeros(m)
    head = min(n - 1, m)
    s2[:head] = np.cumsum(x[:head] * x[:head])
    sa[:head] = np.cumsum(ax[:head])
    wl[1:head] = np.cumsum(ad[:head - 1]) if head > 1 else wl[1:head]
    w = sliding_window_view(x, n)
    s2[n - 1:] = np.einsum("ij,ij->i", w, w)
    sa[n - 1:] = sliding_window_view(ax, n).sum(axis=1)
    if n > 1:
        wl[n - 1:] = sliding_window_view(ad, n - 1).sum(axis=1)
    return _Finish(s2, sa, wl, n)


def BestOf(fn, repeats):
    best = math.inf
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    times.sort()
    return times[0], times[len(times) // 2]


def NumpyWorker(data_path, repeats):
    """Run in a subprocess (possibly with OpenBLAS variables unset): times both formulations."""
    x = np.load(data_path)
    out = {}
    for name, fn in (("cumsum", DescriptorsCumsum), ("sliding_window_view", DescriptorsSlidingView)):
        fn(x, WINDOW)  # warm-up
        best, median = BestOf(lambda f=fn: f(x, WINDOW), repeats)
        out[name] = {"ns_per_sample": best / x.size * 1e9, "median_ns_per_sample": median / x.size * 1e9}
    json.dump(out, sys.stdout)


# ---------------------------------------------------------------- checks
def RelClose(a, b):
    return abs(a - b) <= REL_TOL * max(abs(a), abs(b), 1e-300) or a == b


def CheckDescriptors(peer_checks, reference, check_indices):
    problems = []
    if not peer_checks["alone_matches_joint"]:
        problems.append("a descriptor computed alone differs from the joint loop")
    if not peer_checks["streaming_totals_match_joint"]:
        problems.append("the block-streaming pass's totals differ from the materialised pass")
    if not peer_checks["kernel_matches_joint"]:
        problems.append("FootForceDescriptorBlock's output differs from the materialised pass (bit for bit)")
    for j, name in enumerate(NAMES):
        ours = peer_checks["values"][name]
        ref = reference[j][check_indices]
        for i, a, b in zip(check_indices.tolist(), ours, ref.tolist()):
            if not RelClose(a, b):
                problems.append(f"{name}[{i}]: C++ {a!r} != numpy {b!r}")
        ref_total = math.fsum(reference[j].tolist())
        if not RelClose(peer_checks["totals"][name], ref_total):
            problems.append(f"{name} total: C++ {peer_checks['totals'][name]!r} != numpy {ref_total!r}")
    return problems


def TimeSklearn(train_x, train_y, queries, k, repeats):
    clf = KNeighborsClassifier(n_neighbors=k, algorithm="brute").fit(train_x, train_y)
    rows = [q.reshape(1, -1) for q in queries]
    preds = np.array([clf.predict(r)[0] for r in rows])  # warm-up and the loop's own output
    batch = clf.predict(queries)
    assert np.array_equal(preds, batch), "sklearn single-sample and batch predictions differ"

    def Loop():
        for r in rows:
            clf.predict(r)

    best, median = BestOf(Loop, repeats)
    n = len(rows)
    return preds, {"us_per_query": best / n * 1e6, "median_us_per_query": median / n * 1e6}


def CallgrindInstructions(peer, data_file, kernel, function, num_samples, tmp):
    """Instructions per sample of one streaming pass (callgrind, counting only `function` and what it
    calls): independent of the machine's load. None without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    out = pathlib.Path(tmp) / f"callgrind.{kernel}.out"
    run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={function}",
                          str(peer), "--only", kernel, str(data_file)], capture_output=True, text=True, check=False)
    if run.returncode != 0 or not out.is_file():
        sys.exit(f"error: callgrind run of {kernel} failed: {run.stderr[-2000:]}")
    total = None
    for line in out.read_text().splitlines():
        if line.startswith("summary:") or line.startswith("totals:"):
            total = int(line.split()[1])
    if total is None:
        sys.exit(f"error: no instruction total in {out}")
    return {"instructions": total, "per_sample": total / num_samples, "function": function,
            "note": "valgrind reports no AVX-512, so the AVX2 (x86-64-v3) clone runs under callgrind"}


def Ratio(slow, fast, target, what):
    value = slow / fast if fast > 0 else math.inf
    return {"value": value, "target": target, "meets_target": bool(value >= target), "what": what}


def CpuModel():
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


# ---------------------------------------------------------------- main
def Main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", default="build/release")
    parser.add_argument("--out", default="bench/results/foot_force.json")
    parser.add_argument("--quick", action="store_true", help="small data, few repetitions (smoke run)")
    parser.add_argument("--numpy-worker", nargs=2, metavar=("NPY", "REPEATS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.numpy_worker:
        NumpyWorker(args.numpy_worker[0], int(args.numpy_worker[1]))
        return 0

    num_samples = 100_000 if args.quick else 1_000_000
    num_queries = 100 if args.quick else 1000
    cpp_reps = 3 if args.quick else 30
    numpy_reps = 3 if args.quick else 30
    sklearn_reps = 1 if args.quick else 5

    peer = pathlib.Path(args.build_dir) / "bench" / "underfoot_bench_peer"
    if not peer.is_file():
        sys.exit(f"error: {peer} not found (build with -DUNDERFOOT_BENCH=ON first)")

    rng = np.random.default_rng(SEED)
    samples = MakeSamples(rng, num_samples)
    knn = MakeKnnData(rng, num_queries)
    train_x, train_y, queries, ref_x, ref_y = knn
    check_indices = np.unique(np.concatenate([
        np.arange(0, WINDOW + 2), rng.integers(0, num_samples, size=200), [num_samples - 1]])).astype(np.uint64)
    gap_k3 = MinBoundaryGap(train_x, queries, 3)
    gap_k1 = MinBoundaryGap(ref_x, queries, 1)
    if min(gap_k3, gap_k1) <= 1e-9:
        sys.exit(f"error: near-tie at the k-th neighbour boundary (gaps {gap_k3:.3e}, {gap_k1:.3e}); change SEED")

    problems = []
    with tempfile.TemporaryDirectory(prefix="underfoot_bench_") as tmp:
        data_file = pathlib.Path(tmp) / "foot_force.bin"
        WriteDataFile(data_file, samples, WINDOW, knn, cpp_reps, check_indices)
        print(f"running {peer} ...", file=sys.stderr)
        run = subprocess.run([str(peer), str(data_file)], capture_output=True, text=True, check=False)
        if run.returncode != 0:
            sys.exit(f"error: peer failed ({run.returncode}): {run.stderr}")
        ours = json.loads(run.stdout)
        print("counting instructions (callgrind) ...", file=sys.stderr)
        ours["descriptors"]["callgrind"] = {
            "all_four_kernel": CallgrindInstructions(peer, data_file, "descriptor_kernel", "*StreamAllFourKernel*",
                                                     num_samples, tmp),
            "all_four_streaming": CallgrindInstructions(peer, data_file, "step_block", "*StreamAllFourBlocked*",
                                                        num_samples, tmp)}

        # numpy, in a subprocess whose environment has the OpenBLAS tuning variables unset.
        npy = pathlib.Path(tmp) / "samples.npy"
        np.save(npy, samples)
        present = {v: os.environ[v] for v in OPENBLAS_VARS if v in os.environ}
        env = {k: v for k, v in os.environ.items() if k not in OPENBLAS_VARS}
        print("timing numpy ...", file=sys.stderr)
        worker = subprocess.run([sys.executable, __file__, "--numpy-worker", str(npy), str(numpy_reps)],
                                capture_output=True, text=True, env=env, check=False)
        if worker.returncode != 0:
            sys.exit(f"error: numpy worker failed: {worker.stderr}")
        numpy_t = json.loads(worker.stdout)

    reference = DescriptorsCumsum(samples, WINDOW)
    alternative = DescriptorsSlidingView(samples, WINDOW)
    for j, name in enumerate(NAMES):
        if not np.allclose(reference[j], alternative[j], rtol=REL_TOL, atol=0.0):
            problems.append(f"numpy formulations disagree on {name}")
    problems += CheckDescriptors(ours["checks"], reference, check_indices.astype(np.int64))

    print("timing scikit-learn ...", file=sys.stderr)
    sk_k3_pred, sk_k3 = TimeSklearn(train_x, train_y, queries, 3, sklearn_reps)
    sk_k1_pred, sk_k1 = TimeSklearn(ref_x, ref_y, queries, 1, sklearn_reps)
    for key, ref_pred in (("k3_train", sk_k3_pred), ("k1_reference", sk_k1_pred),
                          ("k3_train_f32", sk_k3_pred), ("k1_reference_f32", sk_k1_pred),
                          ("k3_train_filtered", sk_k3_pred), ("k3_train_f32_filtered", sk_k3_pred)):
        got = np.array(ours["knn"][key]["predictions"])
        bad = np.flatnonzero(got != ref_pred)
        if bad.size:
            problems.append(f"kNN {key}: {bad.size} predictions differ from sklearn (first query {bad[0]})")

    best_numpy_name = min(numpy_t, key=lambda k: numpy_t[k]["ns_per_sample"])
    numpy_ns = numpy_t[best_numpy_name]["ns_per_sample"]
    # The target compares the streaming use (values consumed as produced); the materialised figure
    # (all four output arrays of the whole stream written to memory, as numpy must) is reported too.
    ours_ns = ours["descriptors"]["all_four_streaming"]["ns_per_sample"]
    ours_materialised_ns = ours["descriptors"]["all_four"]["ns_per_sample"]
    ours_kernel_ns = ours["descriptors"]["all_four_kernel"]["ns_per_sample"]
    ours_k3 = ours["knn"]["k3_train"]["timing"]["us_per_query"]
    ours_k3_f32 = ours["knn"]["k3_train_f32"]["timing"]["us_per_query"]
    ours_k1_f32 = ours["knn"]["k1_reference_f32"]["timing"]["us_per_query"]
    ours_k1 = ours["knn"]["k1_reference"]["timing"]["us_per_query"]
    ours_k3_filtered = ours["knn"]["k3_train_filtered"]["timing"]["us_per_query"]
    ours_k3_f32_filtered = ours["knn"]["k3_train_f32_filtered"]["timing"]["us_per_query"]
    ratios = {
        "descriptors_speedup_vs_numpy": Ratio(
            numpy_ns, ours_ns, DESCRIPTOR_TARGET,
            f"numpy ({best_numpy_name}) ns/sample / Underfoot ns/sample, all four descriptors"),
        "descriptors_kernel_speedup_vs_numpy": Ratio(
            numpy_ns, ours_kernel_ns, DESCRIPTOR_KERNEL_TARGET,
            f"numpy ({best_numpy_name}) ns/sample / Underfoot ns/sample, all four descriptors through "
            "FootForceDescriptorBlock (blocks of 4096 samples into four reused arrays), bit-identical to Step"),
        "descriptors_materialised_speedup_vs_numpy": Ratio(
            numpy_ns, ours_materialised_ns, DESCRIPTOR_TARGET,
            f"numpy ({best_numpy_name}) ns/sample / Underfoot ns/sample, all four descriptors written to four "
            "whole-stream arrays like numpy's output"),
        "knn_speedup_vs_sklearn": Ratio(
            sk_k3["us_per_query"], ours_k3, KNN_TARGET,
            f"sklearn us/query / Underfoot us/query, k=3 over {TRAIN_ROWS}x{DIM}"),
        "knn_f32_speedup_vs_sklearn": Ratio(
            sk_k3["us_per_query"], ours_k3_f32, KNN_TARGET,
            f"sklearn us/query / Underfoot us/query, k=3 over {TRAIN_ROWS}x{DIM}, float32 model (same predictions)"),
        "knn_reference_f32_speedup_vs_sklearn": Ratio(
            sk_k1["us_per_query"], ours_k1_f32, KNN_TARGET,
            f"sklearn us/query / Underfoot us/query, k=1 over {NUM_CLASSES} reference rows, float32 model"),
        "knn_reference_speedup_vs_sklearn": Ratio(
            sk_k1["us_per_query"], ours_k1, KNN_TARGET,
            f"sklearn us/query / Underfoot us/query, k=1 over {NUM_CLASSES} reference rows"),
    }
    for v in ours["knn"].values():
        v.pop("predictions", None)  # checked above; not kept in the report
    ours["checks"].pop("values", None)
    ours["checks"]["num_indices_checked"] = len(ours["checks"].pop("indices", []))

    result = {
        "generated_by": "bench/compare_foot_force.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "quick": args.quick,
        "peer": str(peer),
        "machine": {
            "cpu_model": CpuModel(),
            "logical_cpus": os.cpu_count(),
            "kernel": platform.release(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "sklearn": sklearn.__version__,
            "compiler": ours.get("compiler"),
            "cpp_assertions": ours.get("assertions"),
        },
        "openblas_environment": {
            "variables_present": present,
            "unset_for_numpy_timing": sorted(present),
            "note": "OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are removed from the environment of the numpy "
                    "timing subprocess only; the scikit-learn timing runs with the environment as given. "
                    "No variable was set on this run." if not present else
                    "The listed variables were removed from the environment of the numpy timing "
                    "subprocess only; the scikit-learn timing ran with them.",
        },
        "data": {
            "seed": SEED, "num_samples": num_samples, "window_length": WINDOW, "adc_range": [0, ADC_MAX],
            "knn_train_rows": TRAIN_ROWS, "knn_dim": DIM, "knn_classes": NUM_CLASSES,
            "knn_queries": num_queries, "knn_reference_rows": NUM_CLASSES,
            "min_boundary_gap_k3": gap_k3, "min_boundary_gap_k1_reference": gap_k1,
        },
        "method": {
            "underfoot": f"underfoot_bench_peer, std::chrono::steady_clock, best of {cpp_reps} passes over "
                         "the whole stream (descriptors) or all queries (kNN)",
            "numpy": f"best of {numpy_reps} time.perf_counter runs of each formulation; the faster is used",
            "sklearn": f"KNeighborsClassifier(algorithm='brute').fit(train); predict(x.reshape(1, -1)) in a "
                       f"loop over the queries, best of {sklearn_reps} loops",
        },
        "underfoot": ours,
        "numpy": {"formulations": numpy_t, "used": best_numpy_name},
        "sklearn": {"k3_train": sk_k3, "k1_reference": sk_k1},
        "ratios": ratios,
        "issue26_targets": {
            "knn_float64_filtered_under_1us": bool(ours_k3_filtered < 1.0),
            "knn_float32_filtered_under_1us": bool(ours_k3_f32_filtered < 1.0),
            "descriptors_kernel_20x_numpy": ratios["descriptors_kernel_speedup_vs_numpy"]["meets_target"],
        },
        "outputs_match": not problems,
        "problems": problems,
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")

    print(f"descriptors (all four): Underfoot {ours_ns:.2f} ns/sample, numpy ({best_numpy_name}) "
          f"{numpy_ns:.2f} ns/sample")
    print(f"descriptors (all four, FootForceDescriptorBlock): Underfoot {ours_kernel_ns:.2f} ns/sample")
    for name, cg in ours["descriptors"]["callgrind"].items():
        if cg:
            print(f"instructions per sample ({name}, callgrind): {cg['per_sample']:.2f}")
    print(f"kNN k=3 {TRAIN_ROWS}x{DIM}: Underfoot {ours_k3:.3f} us/query, sklearn {sk_k3['us_per_query']:.1f} us/query")
    print(f"kNN k=1 {NUM_CLASSES} refs: Underfoot {ours_k1:.3f} us/query, sklearn {sk_k1['us_per_query']:.1f} us/query")
    print(f"kNN k=3 {TRAIN_ROWS}x{DIM}, float32 model: Underfoot {ours_k3_f32:.3f} us/query")
    for key, us in (("float64", ours_k3_filtered), ("float32", ours_k3_f32_filtered)):
        name = "k3_train_filtered" if key == "float64" else "k3_train_f32_filtered"
        exact = ours["knn"][name]["exact_distances_per_query"]
        flag = "" if us < 1.0 else "   WARNING: not under 1 us (issue 26)"
        print(f"kNN k=3 {TRAIN_ROWS}x{DIM}, {key}, KNearestFiltered: Underfoot {us:.3f} us/query "
              f"({exact:.1f} exact distances a query){flag}")
    for name, r in ratios.items():
        flag = "" if r["meets_target"] else "   WARNING: below target"
        print(f"{name}: {r['value']:.1f}x (target {r['target']:g}x){flag}")
    print(f"wrote {out}")
    if problems:
        print("MISMATCH between Underfoot and the reference implementations:", file=sys.stderr)
        for p in problems[:20]:
            print("  " + p, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(Main())
