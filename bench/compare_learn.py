#!/usr/bin/python3
"""Time to learn a new terrain (issue 24, docs/open_set.md "Learning a new terrain"): `underfoot
learn` on one core against scikit-learn refitting the same forests on the same windows, in one run.

Run with Debian's interpreter (numpy, scikit-learn) after a release build:
    /usr/bin/python3 bench/compare_learn.py --build-dir build/release \\
        [--data ../shared/data/borealtc_husky] [--recipe recipes/borealtc.toml] [--terrain ICE] \\
        [--run 02] [--seconds 10] [--repeats 5] [--quick] [--out bench/results/learn.json]

Steps:
  1. writes the recipe without --terrain in dataset.classes and trains it
     (`underfoot -q train --recipe R --data D`: the recipe's forest, 100 trees; --quick: 20);
  2. --repeats times, pinned to one core (taskset -c 0): `underfoot -q learn -m M --label TERRAIN
     -i wheel=D/TERRAIN/pro_RUN.csv -i imu=D/TERRAIN/imu_RUN.csv --seconds S -o L`, timed whole
     (load the model, read the recording, its features, refit every view's forest on its reservoir,
     write the new model file atomically);
  3. reads L and, per view, fits scikit-learn's RandomForestClassifier (same trees, max_features
     sqrt, min_samples_leaf 1, n_jobs 1) on that view's reservoir (the windows and labels our refit
     used, taken from the file), --repeats times, timed;
  4. writes JSON: medians of both, their ratio, the machine; a learn slower than 2 s (the issue's
     target, default forest) is reported as a warning, not a failure.
--skip-missing: exit 77 when the data, the program or scikit-learn is missing.
"""
import argparse
import datetime
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_common as bc  # noqa: E402



def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default="build/release")
    ap.add_argument("--data", default=str(HERE.parent.parent / "shared" / "data" / "borealtc_husky"))
    ap.add_argument("--recipe", default=str(HERE.parent / "recipes" / "borealtc.toml"))
    ap.add_argument("--terrain", default="ICE")
    ap.add_argument("--run", default="02")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--skip-missing", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results" / "learn.json"))
    a = ap.parse_args()
    exe = pathlib.Path(a.build_dir) / "underfoot"
    data = pathlib.Path(a.data)
    try:
        import numpy as np
        import sklearn
        from sklearn.ensemble import RandomForestClassifier
    except ImportError as e:
        if a.skip_missing:
            print(f"SKIP: {e}")
            return 77
        raise
    if not exe.exists() or not data.is_dir() or shutil.which("taskset") is None:
        if a.skip_missing:
            print(f"SKIP: {exe}, {data} or taskset missing")
            return 77
        bc.Log(f"error: {exe} or {data} missing")
        return 2
    load_start = os.getloadavg()
    t_start = time.monotonic()
    work = pathlib.Path(tempfile.mkdtemp(prefix="underfoot_learn_bench_"))
    try:
        text = pathlib.Path(a.recipe).read_text()
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("# underfoot-checksum") and
                         not ln.startswith("sealed"))
        classes = re.search(r'^classes = \[(.*)\]', text, re.M)
        names = [c.strip().strip('"') for c in classes.group(1).split(",")]
        if a.terrain not in names:
            bc.Log(f"error: {a.terrain} is not one of the recipe's classes {names}")
            return 2
        kept = [c for c in names if c != a.terrain]
        text = text[:classes.start()] + "classes = [" + ", ".join(f'"{c}"' for c in kept) + "]" + text[classes.end():]
        recipe = work / "without.toml"
        recipe.write_text(text + "\n")
        model, learned = work / "model.ufm", work / "learned.ufm"
        cmd = [str(exe), "-q", "train", "--recipe", str(recipe), "--data", str(data), "-o", str(model)]
        if a.quick:
            cmd.append("--quick")
        bc.Log("  " + " ".join(cmd))
        subprocess.run(cmd, check=True, capture_output=True)
        inputs = ["-i", f"wheel={data}/{a.terrain}/pro_{a.run}.csv"]
        imu = data / a.terrain / f"imu_{a.run}.csv"
        if imu.exists():
            inputs += ["-i", f"imu={imu}"]
        learn = ["taskset", "-c", "0", str(exe), "-q", "learn", "-m", str(model), "--label", a.terrain, *inputs,
                 "--seconds", str(a.seconds), "-o", str(learned)]
        bc.Log("  " + " ".join(learn))
        ours = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            subprocess.run(learn, check=True, capture_output=True)
            ours.append(time.perf_counter() - t0)
        payload = bc.ReadModelFile(learned)
        views, peer = [], []
        fits = []
        for v in payload["views"]:
            u = v["unknown"]
            dim = len(u["mean"])
            X = np.asarray(u["reference"], dtype=np.float64).reshape(-1, dim)
            y = np.asarray(u["reference_labels"])
            clf = v["classifier"]
            views.append({"name": v["name"], "reservoir_windows": int(X.shape[0]), "features": dim,
                          "trees": clf["params"]["num_trees"]})
            fits.append((X, y, views[-1]["trees"]))
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            for X, y, trees in fits:
                RandomForestClassifier(n_estimators=trees, max_features="sqrt", min_samples_leaf=1, n_jobs=1,
                                       random_state=1).fit(X, y)
            peer.append(time.perf_counter() - t0)
        ours_s, peer_s = statistics.median(ours), statistics.median(peer)
        result = {
            "what": "learn a new terrain from a recording's first seconds: underfoot learn (whole command, one core) "
                    "vs scikit-learn refitting the same forests on the same reservoir windows (fit only, n_jobs 1)",
            "date": datetime.date.today().isoformat(),
            "recipe": a.recipe, "terrain": a.terrain, "run": a.run, "seconds": a.seconds, "quick": a.quick,
            "views": views, "repeats": a.repeats,
            "underfoot_learn_s": {"median": ours_s, "all": ours},
            "sklearn_fit_s": {"median": peer_s, "all": peer},
            "ratio": bc.Ratio(peer_s, ours_s, "sklearn fit time / underfoot learn time"),
            "target_s": 2.0,
            "machine": bc.Machine(sklearn=sklearn.__version__),
            "command": " ".join(learn),
            "problems": [],
        }
        result["wall_s"] = time.monotonic() - t_start

        def table(r):
            shapes = ", ".join(f"{v['name']} {v['reservoir_windows']} x {v['features']}" for v in r["views"])
            print(f"learn {r['terrain']} from {r['seconds']:g} s of run {r['run']}: underfoot {r['underfoot_learn_s']['median']:.3f} s "
                  f"(whole command, one core), scikit-learn fit {r['sklearn_fit_s']['median']:.3f} s: "
                  f"{r['ratio']['value']:.2f}x; views {shapes}")
            if r["underfoot_learn_s"]["median"] > r["target_s"]:
                print(f"WARNING: above the {r['target_s']:g} s target")

        return bc.FinishRun(result, a.out, table, load_start, os.getloadavg())
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
