#!/usr/bin/python3
"""Benchmark of the Python bindings (docs/python.md), run with the system interpreter:

    PYTHONPATH=build/<preset>/python /usr/bin/python3 bench/python_bench.py [--quick] [--out FILE]

(a) Per-call overhead of one-row prediction through the binding: ``Classifier.predict_one(x)``
    (kNN and a small random forest), against the C++ cost of the same prediction measured inside one
    call (``predict`` of 10^4 rows / 10^4), so overhead = one call - per-row C++ cost; with the
    scikit-learn wrapper's ``predict(x.reshape(1, -1))`` and scikit-learn's own
    ``KNeighborsClassifier.predict`` on one row for context.
(b) Throughput of the batch descriptor functions of ``underfoot.descriptors`` against numpy
    written the obvious way (``sliding_window_view`` + reductions) on the same array: input samples
    per second for each, the ratio, and a check that both give the same numbers (the script fails,
    exit status 1, if they do not). The single cheap statistics (mean, std, min, max, rms, mav,
    waveform length) are also printed as a table of their own, with the CPU named; they take a few
    milliseconds each, so they get more repeats (CHEAP_REPEATS) than the others.

Writes a JSON file (default bench/results/python.json; a ``--quick`` smoke run of a few seconds
writes one only with ``--out``, so it never overwrites the full figures) and prints a table;
progress goes to stderr. Every figure is taken twice, as CPU time of this process
(time.process_time: what the work costs, even on a machine shared with other jobs) and as wall time
(which then also holds the waits for a core); the headline is CPU time. Each is the best
(throughput) or the median/mean (per call) of several repeats; the load average at the start and
the end is recorded with them. One-row predictions take a new row each call, as in live use.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import pathlib
import platform
import statistics
import sys
import time

import numpy as np

try:
    import underfoot
    from underfoot import descriptors as D
except ImportError as e:  # pragma: no cover - a usage error
    sys.exit(f"python_bench: cannot import underfoot ({e}); run with PYTHONPATH=build/<preset>/python /usr/bin/python3")

ROOT = pathlib.Path(__file__).resolve().parents[1]


def log(msg):
    print(f"[python_bench] {msg}", file=sys.stderr, flush=True)


def machine_info():
    cpu = ""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import scipy
    import sklearn

    return {
        "nproc": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)),
        "cpu": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "python_executable": sys.executable,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "sklearn": sklearn.__version__,
        "underfoot_module": str(pathlib.Path(underfoot._underfoot.__file__).resolve()),
        "load_average_start": list(os.getloadavg()),
    }


# ---------------------------------------------------------------------------------------------
# (a) per-call overhead


CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}


def timed(fn, number):
    """CPU and wall seconds of `number` calls of fn (the loop of timeit: no per-call bookkeeping)."""
    it = itertools.repeat(None, number)
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in it:
        fn()
    return time.process_time() - c0, time.perf_counter() - w0


def summary(values):
    return {"mean_s": statistics.fmean(values), "median_s": statistics.median(values), "min_s": min(values)}


def per_call(fn, calls_per_sample, samples):
    """Seconds per call, CPU and wall, over `samples` timings of `calls_per_sample` calls each."""
    timed(fn, min(calls_per_sample, 1000))  # warm-up
    runs = [timed(fn, calls_per_sample) for _ in range(samples)]
    return {"cpu": summary([c / calls_per_sample for c, _ in runs]), "wall": summary([w / calls_per_sample for _, w in runs]),
            "samples": samples, "calls_per_sample": calls_per_sample}


def batch_per_row(fn, rows, repeats):
    """Seconds per row of one call over `rows` rows, CPU and wall (best of `repeats`)."""
    fn()
    runs = [timed(fn, 1) for _ in range(repeats)]
    return {"cpu_per_row_s": min(c for c, _ in runs) / rows, "wall_per_row_s": min(w for _, w in runs) / rows, "rows": rows,
            "repeats": repeats}


def bench_overhead(quick):
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(1)
    n_train, dim, classes = 300, 8, 4
    X = rng.standard_normal((n_train, dim))
    y = rng.integers(0, classes, n_train).astype(np.int32)
    x = rng.standard_normal(dim)
    rows = 2_000 if quick else 10_000
    Xb = rng.standard_normal((rows, dim))
    calls, samples = (2_000, 20) if quick else (10_000, 100)
    results = {"train_rows": n_train, "features": dim, "classes": classes}

    models = {
        "knn": 'type = "knn"\nk = 3\n',
        "random_forest": 'type = "random_forest"\nnum_trees = 10\nmax_depth = 6\nseed = 1\nthreads = 1\n',
    }
    for name, table in models.items():
        log(f"(a) predict_one: {name}")
        c = underfoot.Classifier(table)
        c.fit(X, y, classes)
        # The single-row path and the batch path must agree before their times are compared.
        labels = c.predict(Xb[:200])
        one = np.array([c.predict_one(r) for r in Xb[:200]], dtype=np.int32)
        if not np.array_equal(labels, one):
            sys.exit(f"python_bench: {name}: predict_one disagrees with predict")
        # A new row every call, as in live use (the same row over and over would let the branch
        # predictor learn its neighbour search and flatter the single-call time).
        rows_cycle = itertools.cycle(list(Xb[:4096]))
        single = per_call(lambda: c.predict_one(next(rows_cycle)), calls, samples)
        batch = batch_per_row(lambda: c.predict(Xb), rows, 5 if quick else 9)
        results[name] = {
            "model_table": table,
            "predict_one": single,
            "cpp_per_row": batch,
            "overhead_cpu_median_s": single["cpu"]["median_s"] - batch["cpu_per_row_s"],
            "overhead_cpu_mean_s": single["cpu"]["mean_s"] - batch["cpu_per_row_s"],
            "overhead_wall_median_s": single["wall"]["median_s"] - batch["wall_per_row_s"],
            "overhead_wall_mean_s": single["wall"]["mean_s"] - batch["wall_per_row_s"],
        }

    log("(a) sklearn wrapper and sklearn")
    wrapper = underfoot.KNNClassifier(k=3).fit(X, y)
    xr = x.reshape(1, -1)  # one row, as in the brief (the wrapper's validation dominates, not the search)
    ours = underfoot.Classifier(models["knn"])
    ours.fit(X, y, classes)
    if wrapper.predict(xr)[0] != ours.predict_one(x):
        sys.exit("python_bench: KNNClassifier.predict disagrees with Classifier.predict_one")
    sk = KNeighborsClassifier(n_neighbors=3).fit(X, y)
    w_calls, w_samples = (500, 10) if quick else (2_000, 30)
    results["knn_sklearn_wrapper_predict_1row"] = per_call(lambda: wrapper.predict(xr), w_calls, w_samples)
    results["sklearn_kneighbors_predict_1row"] = per_call(lambda: sk.predict(xr), max(50, w_calls // 10), w_samples)
    # Floors of a call into the extension: a property read (no argument), and a descriptor of an
    # 8-sample array (one numpy argument converted, a trivial computation).
    results["python_noop_call"] = per_call(lambda: None, calls, samples)
    floor_cycle = itertools.cycle(list(Xb[:4096]))
    results["python_next_row_call"] = per_call(lambda: next(floor_cycle), calls, samples)
    results["binding_property_read"] = per_call(lambda: ours.dim, calls, samples)
    results["binding_mean_of_8_samples"] = per_call(lambda: D.mean(x), calls, samples)
    return results


# ---------------------------------------------------------------------------------------------
# (b) descriptor throughput


def np_windows(x, length, hop):
    return np.lib.stride_tricks.sliding_window_view(x, length)[::hop]


def np_moments(w):
    m = w.mean(axis=1, keepdims=True)
    d = w - m
    d2 = d * d
    m2 = d2.mean(axis=1)
    return d, d2, m2


def np_skew(w):
    d, d2, m2 = np_moments(w)
    return (d2 * d).mean(axis=1) / m2**1.5


def np_kurtosis(w):
    d, d2, m2 = np_moments(w)
    return (d2 * d2).mean(axis=1) / m2**2 - 3.0


def np_zcr(w):
    d = w - w.mean(axis=1, keepdims=True)
    s = np.sign(d)
    return np.count_nonzero(s[:, 1:] * s[:, :-1] < 0, axis=1) / (w.shape[1] - 1)


def np_mobility(w):
    return np.sqrt(np.diff(w, axis=1).var(axis=1) / w.var(axis=1))


def np_complexity(w):
    dx = np.diff(w, axis=1)
    return np.sqrt(np.diff(dx, axis=1).var(axis=1) / dx.var(axis=1)) / np.sqrt(dx.var(axis=1) / w.var(axis=1))


NP_STATS = {
    "mean": lambda w: w.mean(axis=1),
    "std": lambda w: w.std(axis=1),
    "min": lambda w: w.min(axis=1),
    "max": lambda w: w.max(axis=1),
    "rms": lambda w: np.sqrt(np.mean(w * w, axis=1)),
    "mav": lambda w: np.mean(np.abs(w), axis=1),
    "waveform_length": lambda w: np.abs(np.diff(w, axis=1)).sum(axis=1),
    "skewness": np_skew,
    "kurtosis": np_kurtosis,
    "zero_crossing_rate": np_zcr,
    "hjorth_activity": lambda w: w.var(axis=1),
    "hjorth_mobility": np_mobility,
    "hjorth_complexity": np_complexity,
}
RECIPE = {"waveform_length": "wl", "zero_crossing_rate": "zcr"}
# One cheap statistic over many windows (issue 22): each against numpy's equivalent, same data.
CHEAP = ("mean", "std", "min", "max", "rms", "mav", "waveform_length")
CHEAP_REPEATS = {"quick": 3, "full": 15}


def best_times(fns, repeats):
    """Outputs and the best CPU and wall seconds of each function, timed in alternation so that a
    shared machine's load falls on all of them alike."""
    outs = [fn() for fn in fns]
    runs = [[] for _ in fns]
    for _ in range(repeats):
        for fn, r in zip(fns, runs):
            r.append(timed(fn, 1))
    return outs, [{"cpu_s": min(c for c, _ in r), "wall_s": min(w for _, w in r)} for r in runs]


def bench_throughput(quick):
    n = 200_000 if quick else 10_000_000
    length, hop, fs = 256, 128, 400.0
    repeats = 2 if quick else 3
    rng = np.random.default_rng(2)
    t = np.arange(n) / fs
    x = 9.81 + 0.5 * np.sin(2 * np.pi * 7.0 * t) + 0.2 * rng.standard_normal(n)
    y = 0.3 * x + 0.2 * rng.standard_normal(n)
    w = np_windows(x, length, hop)
    wy = np_windows(y, length, hop)
    bands = np.array([[0.0, 10.0], [10.0, 50.0], [50.0, 100.0], [100.0, fs / 2]])
    nfft = 256
    freqs = np.arange(nfft // 2 + 1) * fs / nfft

    def np_power(win):
        c = win - win.mean(axis=1, keepdims=True)
        return np.abs(np.fft.rfft(c, n=nfft, axis=1)) ** 2 / win.shape[1]

    def np_bands(win):
        p = np_power(win)
        cols = []
        for lo, hi in bands:
            sel = (freqs >= lo) & ((freqs < hi) | ((hi == fs / 2) & (freqs <= hi)))
            cols.append(p[:, sel].sum(axis=1))
        return np.stack(cols, axis=1)

    def np_pearson(a, b):
        da = a - a.mean(axis=1, keepdims=True)
        db = b - b.mean(axis=1, keepdims=True)
        return (da * db).sum(axis=1) / np.sqrt((da * da).sum(axis=1) * (db * db).sum(axis=1))

    all13 = [RECIPE.get(k, k) for k in NP_STATS]

    cases = []  # name, ours, numpy, rtol, atol
    for name, ref in NP_STATS.items():
        cases.append((name, lambda f=getattr(D, name): f(x, length, hop), lambda r=ref: r(w), 1e-9, 1e-12))
    cases.append(("window_stats (13 statistics)", lambda: D.window_stats(x, length, hop, stats=all13),
                  lambda: np.stack([r(w) for r in NP_STATS.values()], axis=1), 1e-9, 1e-12))
    cases.append(("power_spectrum (nfft 256)", lambda: D.power_spectrum(x, length, hop, nfft=nfft), lambda: np_power(w), 1e-9, 1e-9))
    cases.append(("band_energies (4 bands)", lambda: D.band_energies(x, length, hop, sample_rate_hz=fs, bands=bands), lambda: np_bands(w),
                  1e-9, 1e-9))
    cases.append(("spectral_centroid", lambda: D.spectral_centroid(x, length, hop, sample_rate_hz=fs),
                  lambda: (np_power(w) * freqs).sum(axis=1) / np_power(w).sum(axis=1), 1e-9, 1e-9))
    cases.append(("pearson_correlation", lambda: D.pearson_correlation(x, y, length, hop), lambda: np_pearson(w, wy), 1e-9, 1e-12))

    # The foot-force curve: the descriptors after every sample over an N = 38 window (ADC counts).
    # numpy the smart way: window sums as differences of cumulative sums, exact for 10-bit counts
    # (every partial sum stays below 2^53).
    adc = np.clip(np.round(500 + 300 * np.sin(2 * np.pi * t * 1.3) + rng.normal(0, 20, n)), 0, 1023).astype(np.int32)
    n38 = 38

    def np_foot_force():
        a = adc.astype(np.float64)
        c2 = np.concatenate(([0.0], np.cumsum(a * a)))
        c1 = np.concatenate(([0.0], np.cumsum(np.abs(a))))
        cd = np.concatenate(([0.0], np.cumsum(np.abs(np.diff(a)))))
        sq = c2[n38:] - c2[:-n38]
        return np.stack([np.sqrt(sq / n38), (c1[n38:] - c1[:-n38]) / n38, sq / (n38 - 1), cd[n38 - 1:] - cd[:-(n38 - 1)]], axis=1)

    cases.append(("foot_force_descriptors (N 38, every sample, int32)",
                  lambda: D.foot_force_descriptors(adc, n38)[n38 - 1:], np_foot_force, 1e-12, 1e-9))

    cheap_repeats = CHEAP_REPEATS["quick" if quick else "full"]
    results = {"samples": n, "window_length": length, "hop": hop, "sample_rate_hz": fs, "repeats": repeats,
               "cheap_repeats": cheap_repeats, "cheap": list(CHEAP),
               "samples_per_s_means": "input signal samples per second of CPU time (time.process_time) or of wall time, "
                                      "best of repeats; every case runs on one core",
               "cases": []}
    failures = []
    for name, ours, ref, rtol, atol in cases:
        log(f"(b) {name}")
        (a, b), (t_ours, t_np) = best_times([ours, ref], cheap_repeats if name in CHEAP else repeats)
        ok = a.shape == b.shape and np.allclose(a, b, rtol=rtol, atol=atol)
        err = float(np.max(np.abs(a - b) / (atol + rtol * np.abs(b)))) if a.shape == b.shape else float("inf")
        if not ok:
            failures.append(name)
        results["cases"].append({
            "name": name,
            "ours_cpu_s": t_ours["cpu_s"], "ours_wall_s": t_ours["wall_s"], "numpy_cpu_s": t_np["cpu_s"], "numpy_wall_s": t_np["wall_s"],
            "ours_samples_per_cpu_s": n / t_ours["cpu_s"], "numpy_samples_per_cpu_s": n / t_np["cpu_s"],
            "ours_samples_per_wall_s": n / t_ours["wall_s"], "numpy_samples_per_wall_s": n / t_np["wall_s"],
            "speedup_cpu": t_np["cpu_s"] / t_ours["cpu_s"], "speedup_wall": t_np["wall_s"] / t_ours["wall_s"],
            "agree": bool(ok), "rtol": rtol, "atol": atol, "max_error_over_tolerance": err, "shape": list(a.shape),
        })
    return results, failures


def print_table(r):
    a = r["overhead"]
    us = 1e6
    print("\n(a) one-row predict through the binding (microseconds per call; CPU time, wall time in brackets)")
    print(f"{'path':<52}{'median':>18}{'mean':>18}")

    def row(label, cpu_median, cpu_mean, wall_median=None, wall_mean=None):
        cells = [f"{c * us:8.3f}" + (f" ({w * us:7.3f})" if w is not None else " " * 10)
                 for c, w in ((cpu_median, wall_median), (cpu_mean, wall_mean))]
        print(f"{label:<52}" + "".join(f"{c:>18}" for c in cells))

    for name in ("knn", "random_forest"):
        s = a[name]
        one, per_row = s["predict_one"], s["cpp_per_row"]
        row(f"Classifier({name}).predict_one(x)", one["cpu"]["median_s"], one["cpu"]["mean_s"], one["wall"]["median_s"],
            one["wall"]["mean_s"])
        row(f"  C++ cost per row (predict of {per_row['rows']} rows)", per_row["cpu_per_row_s"], per_row["cpu_per_row_s"],
            per_row["wall_per_row_s"], per_row["wall_per_row_s"])
        row("  overhead = one call - C++ per row", s["overhead_cpu_median_s"], s["overhead_cpu_mean_s"], s["overhead_wall_median_s"],
            s["overhead_wall_mean_s"])
    for key, label in (("knn_sklearn_wrapper_predict_1row", "underfoot.KNNClassifier.predict(1 row)"),
                       ("sklearn_kneighbors_predict_1row", "sklearn KNeighborsClassifier.predict(1 row)"),
                       ("python_noop_call", "python no-op lambda call (loop floor)"),
                       ("python_next_row_call", "next row of the cycle (in predict_one's figure)"),
                       ("binding_property_read", "Classifier.dim (a call into the extension)"),
                       ("binding_mean_of_8_samples", "descriptors.mean(x) of the same 8 values")):
        v = a[key]
        row(label, v["cpu"]["median_s"], v["cpu"]["mean_s"], v["wall"]["median_s"], v["wall"]["mean_s"])
    b = r["throughput"]
    cpu = r["machine"].get("cpu") or "unknown CPU"
    print(f"\n(b) descriptors over {b['samples']:,} samples, window {b['window_length']} hop {b['hop']} on {cpu} "
          "(million input samples per CPU second, best of repeats; ratio = numpy time / ours)")
    print(f"{'descriptor':<52}{'ours':>10}{'numpy':>10}{'ratio':>8}{'wall ratio':>12}  agree")
    for c in b["cases"]:
        print(f"{c['name']:<52}{c['ours_samples_per_cpu_s'] / 1e6:>10.1f}{c['numpy_samples_per_cpu_s'] / 1e6:>10.1f}"
              f"{c['speedup_cpu']:>8.2f}{c['speedup_wall']:>12.2f}  {'yes' if c['agree'] else 'NO'}")
    print(f"\n(c) one cheap statistic over {b['samples']:,} samples, window {b['window_length']} hop {b['hop']}, on {cpu}: "
          f"milliseconds per call (CPU time, best of {b['cheap_repeats']}; wall time in brackets), ratio = numpy time / ours")
    print(f"{'statistic':<20}{'ours':>18}{'numpy':>18}{'ratio':>8}{'wall ratio':>12}")
    for c in b["cases"]:
        if c["name"] in CHEAP:
            print(f"{c['name']:<20}{c['ours_cpu_s'] * 1e3:>9.2f} ({c['ours_wall_s'] * 1e3:6.2f})"
                  f"{c['numpy_cpu_s'] * 1e3:>9.2f} ({c['numpy_wall_s'] * 1e3:6.2f}){c['speedup_cpu']:>8.2f}{c['speedup_wall']:>12.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run of a few seconds (small arrays, few repeats)")
    ap.add_argument("--out", type=pathlib.Path,
                    help="JSON output (default bench/results/python.json; a --quick run writes one only when given --out)")
    args = ap.parse_args()
    out = args.out or (None if args.quick else ROOT / "bench" / "results" / "python.json")
    t0 = time.perf_counter()
    result = {"benchmark": "python bindings", "quick": args.quick,
              "command": f"PYTHONPATH={os.environ.get('PYTHONPATH', '')} {sys.executable} " + " ".join(sys.argv),
              "machine": machine_info()}
    result["overhead"] = bench_overhead(args.quick)
    result["throughput"], failures = bench_throughput(args.quick)
    result["machine"]["load_average_end"] = list(os.getloadavg())
    result["wall_s"] = time.perf_counter() - t0
    result["all_agree"] = not failures
    print_table(result)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2) + "\n")
        log(f"wrote {out} in {result['wall_s']:.1f} s")
    else:
        log(f"quick run done in {result['wall_s']:.1f} s (no JSON written; pass --out FILE to keep one)")
    if failures:
        log("outputs disagree with numpy: " + ", ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
