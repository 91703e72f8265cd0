#!/usr/bin/python3
"""Side-by-side benchmark of `underfoot evaluate --recipe` against an equivalent numpy/scipy/sklearn
pipeline driven by the same recipe file, on the same windows and the same folds.

Run with Debian's interpreter (it has numpy, scipy and scikit-learn), after a release build:
    /usr/bin/python3 bench/compare_borealtc.py --build-dir build/release \
        --data ../shared/data/borealtc_husky --recipe recipes/borealtc.toml \
        [--quick] [--out bench/results/borealtc.json]

Steps (bench/README_borealtc.md has the details):
  1. runs `BUILD/underfoot -q evaluate --recipe R --data D --json W/result.json
     --export-windows W/windows.csv [--quick]` and reads its timing;
  2. runs the same pipeline in numpy/scipy/sklearn (recipe parsed with tomllib): read the CSVs,
     measure rates, resample onto the common clock (np.interp), evaluate the derived expressions,
     cut the windows of docs/recipes.md (sliding_window_view), compute every feature block, and
     run the k-fold RandomForestClassifier CV of protocols (a) and (b) with the fold columns of
     the exported CSV; reading, features and CV are timed separately;
  3. checks that the numpy features equal the exported C++ features (same windows, same column
     names and order) to a relative 1e-6 and prints the max relative difference per block;
  4. writes JSON: both timings, ratios (numpy time / Underfoot time) per stage and overall, both
     accuracies, the machine and the versions.

Exit status 1 when the features (or the windows, or the column names) disagree, 2 when the CLI
fails. --no-cli runs the numpy side alone with its own seeded folds (to test the script before the
CLI exists); --numpy-export FILE writes the numpy side's windows in the exported-windows format.
"""
import argparse
import ast
import csv
import datetime
import json
import math
import operator
import os
import pathlib
import platform
import re
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np
import scipy
import sklearn
from numpy.lib.stride_tricks import sliding_window_view
from sklearn.ensemble import RandomForestClassifier

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tools"))
from windows_csv import META_COLUMNS, ReadWindowsCsv  # noqa: E402  (shared with the baseline tool)

REL_TOL = 1e-6
# |a - b| is divided by max(|a|, |b|, FLOOR_FRACTION * max |column|): a value that is zero up to
# rounding (the skewness of a symmetric window, a correlation of 1e-15) is compared on the scale
# of its column instead of on its own scale.
FLOOR_FRACTION = 1e-6
QUICK_TREES = 20
QUICK_REPETITIONS = 1
VIEWS = ("full", "required")
PROTOCOLS = ("a", "b")


def Log(msg):
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------- recipe
class RecipeError(Exception):
    pass


def FeatureNumber(v):
    """How a band edge appears in a feature name: 2 -> "2", 2.0 -> "2", 0.5 -> "0.5"."""
    v = float(v)
    return str(int(v)) if v.is_integer() else repr(v)


def WholeSamples(seconds, rate, what):
    n = seconds * rate
    r = round(n)
    if abs(n - r) > 1e-9 * max(1.0, abs(n)):
        raise RecipeError(f"{what} = {seconds} s is not a whole number of clock samples")
    return int(r)


class Expr:
    """A derived-channel expression: names, numbers, + - * /, unary -, abs/sqrt/min/max."""
    BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv}
    FUNCS = {"abs": (1, np.abs), "sqrt": (1, np.sqrt), "min": (2, np.minimum),
             "max": (2, np.maximum)}

    def __init__(self, name, text, known):
        self.name, self.text = name, text
        try:
            self.tree = ast.parse(text, mode="eval").body
        except SyntaxError as e:
            raise RecipeError(f"derived.{name}: cannot parse {text!r}: {e.msg}") from None
        self.names = set()
        self._Check(self.tree, known)

    def _Check(self, node, known):
        if isinstance(node, ast.BinOp) and type(node.op) in self.BINOPS:
            self._Check(node.left, known)
            self._Check(node.right, known)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            self._Check(node.operand, known)
        elif isinstance(node, ast.Constant) and type(node.value) in (int, float):
            pass
        elif isinstance(node, ast.Name):
            if node.id not in known:
                raise RecipeError(f"derived.{self.name}: unknown channel {node.id!r}")
            self.names.add(node.id)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in self.FUNCS and not node.keywords):
            arity = self.FUNCS[node.func.id][0]
            if len(node.args) != arity:
                raise RecipeError(f"derived.{self.name}: {node.func.id} takes {arity} argument(s)")
            for a in node.args:
                self._Check(a, known)
        else:
            raise RecipeError(f"derived.{self.name}: {ast.dump(node)[:60]} is not allowed")

    def Eval(self, env):
        return self._Eval(self.tree, env)

    def _Eval(self, node, env):
        if isinstance(node, ast.BinOp):
            return self.BINOPS[type(node.op)](self._Eval(node.left, env),
                                              self._Eval(node.right, env))
        if isinstance(node, ast.UnaryOp):
            v = self._Eval(node.operand, env)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return env[node.id]
        return self.FUNCS[node.func.id][1](*[self._Eval(a, env) for a in node.args])


class Recipe:
    def __init__(self, path):
        self.path = pathlib.Path(path)
        with open(self.path, "rb") as f:
            doc = tomllib.load(f)
        if doc.get("recipe_version") != 1:
            raise RecipeError(f"{path}: recipe_version must be 1")
        self.name = doc.get("name", self.path.stem)
        ds = doc["dataset"]
        self.classes = list(ds["classes"])
        self.streams = {}  # name -> dict, in file order
        self.channel_streams = {}  # channel -> frozenset of stream names it needs
        for sname, s in doc["streams"].items():
            rate = s.get("rate_hz", "measure")
            self.streams[sname] = {"file": s["file"], "time_column": s["time_column"],
                                   "channels": list(s["channels"]), "rate_hz": rate,
                                   "required": bool(s["required"])}
            for c in s["channels"]:
                if c in self.channel_streams:
                    raise RecipeError(f"streams.{sname}: channel {c!r} is defined twice")
                self.channel_streams[c] = frozenset([sname])
        self.first_required = next(n for n, s in self.streams.items() if s["required"])
        self.required_streams = frozenset(n for n, s in self.streams.items() if s["required"])
        self.clock_rate = float(doc["clock"]["rate_hz"])
        self.method = doc["clock"].get("method", "linear")
        if self.method not in ("linear", "hold"):
            raise RecipeError(f"clock.method: {self.method!r}")
        self.derived = []
        for dname, text in doc.get("derived", {}).items():
            e = Expr(dname, text, self.channel_streams)
            self.derived.append(e)
            self.channel_streams[dname] = frozenset().union(
                *[self.channel_streams[n] for n in e.names]) if e.names else frozenset()
        w = doc["windows"]
        self.L = WholeSamples(w["length_s"], self.clock_rate, "windows.length_s")
        self.H = WholeSamples(w["hop_s"], self.clock_rate, "windows.hop_s")
        if self.L < 2 or self.H < 1:
            raise RecipeError("windows: need L >= 2 and H >= 1 clock samples")
        self.blocks = []
        for i, b in enumerate(doc.get("features", [])):
            if "stats" in b:
                blk = {"kind": "stats", "channels": list(b["channels"]), "stats": list(b["stats"])}
                blk["names"] = [f"{c}.{s}" for c in blk["channels"] for s in blk["stats"]]
                blk["needs"] = [self.channel_streams[c] for c in blk["channels"]
                                for _ in blk["stats"]]
                unknown = set(blk["stats"]) - set(STAT_NAMES)
                if unknown:
                    raise RecipeError(f"features[{i}].stats: unknown {sorted(unknown)}")
            elif "bands_hz" in b:
                blk = {"kind": "bands", "channels": list(b["channels"]),
                       "bands": [(float(lo), float(hi)) for lo, hi in b["bands_hz"]],
                       "nfft": int(b["nfft"]), "log": bool(b.get("log", False)),
                       "window": b.get("window", "none")}
                if blk["nfft"] < self.L or blk["nfft"] & (blk["nfft"] - 1):
                    raise RecipeError(f"features[{i}].nfft must be a power of two >= L")
                blk["names"] = [f"{c}.band_{FeatureNumber(lo)}_{FeatureNumber(hi)}"
                                for c in blk["channels"] for lo, hi in b["bands_hz"]]
                blk["needs"] = [self.channel_streams[c] for c in blk["channels"]
                                for _ in blk["bands"]]
            elif "correlations" in b:
                blk = {"kind": "corr", "pairs": [tuple(p) for p in b["correlations"]]}
                blk["channels"] = sorted({c for p in blk["pairs"] for c in p})
                blk["names"] = [f"corr.{a}.{b_}" for a, b_ in blk["pairs"]]
                blk["needs"] = [self.channel_streams[a] | self.channel_streams[b_]
                                for a, b_ in blk["pairs"]]
            else:
                raise RecipeError(f"features[{i}]: no stats, bands_hz or correlations")
            for c in blk["channels"]:
                if c not in self.channel_streams:
                    raise RecipeError(f"features[{i}]: unknown channel {c!r}")
            blk["label"] = f"{i}:{blk['kind']}"
            self.blocks.append(blk)
        self.feature_names = [n for b in self.blocks for n in b["names"]]
        self.feature_needs = [s for b in self.blocks for s in b["needs"]]
        self.feature_block = [b["label"] for b in self.blocks for _ in b["names"]]
        m = doc.get("model", {})
        self.model = {"type": m.get("type", "random_forest"), "num_trees": m.get("num_trees", 100),
                      "max_depth": m.get("max_depth", 0),
                      "min_samples_split": m.get("min_samples_split", 2),
                      "min_samples_leaf": m.get("min_samples_leaf", 1),
                      "max_features": m.get("max_features", 0), "seed": m.get("seed", 0),
                      "threads": m.get("threads", 2)}
        self.smoothing = dict(doc.get("smoothing", {"type": "none"}))
        ev = doc["evaluation"]
        self.folds = int(ev["folds"])
        self.P = WholeSamples(ev["partition_s"], self.clock_rate, "evaluation.partition_s")
        self.repetitions = int(ev.get("repetitions", 1))
        self.seed = int(ev.get("seed", 0))
        self.missing = ev.get("missing_streams", "fallback")
        # Which features each view uses: full = all; required = those of the required streams.
        self.view_features = {
            "full": np.arange(len(self.feature_names)),
            "required": np.array([i for i, s in enumerate(self.feature_needs)
                                  if s <= self.required_streams], dtype=int)}
        self.views = ("full", "required") if self.missing == "fallback" else ("full",)


# ---------------------------------------------------------------- reading
def RunIds(folder, pattern):
    pre, post = pattern.split("{run}")
    rx = re.compile(re.escape(pre) + r"([A-Za-z0-9_-]+)" + re.escape(post) + r"\Z")
    ids = []
    for p in sorted(folder.iterdir()):
        m = rx.match(p.name)
        if m and p.is_file():
            ids.append(m.group(1))
    return ids


def ReadStream(path, stream):
    with open(path) as f:
        header = f.readline().rstrip("\r\n").split(",")
    cols = [stream["time_column"]] + stream["channels"]
    try:
        idx = [header.index(c) for c in cols]
    except ValueError as e:
        raise RecipeError(f"{path}:1: missing column ({e})") from None
    a = np.loadtxt(path, delimiter=",", skiprows=1, usecols=idx, ndmin=2, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        r = int(np.argwhere(~np.isfinite(a))[0][0])
        raise RecipeError(f"{path}:{r + 2}: non-finite value")
    t = a[:, 0].copy()
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise RecipeError(f"{path}:{int(np.argmax(dt <= 0)) + 3}: time does not increase")
    measured = 1.0 / float(np.median(dt))
    rate = measured
    if stream["rate_hz"] != "measure":
        rate = float(stream["rate_hz"])
        if abs(measured - rate) > 0.05 * rate:
            raise RecipeError(f"{path}: measured rate {measured:.4g} Hz != stated {rate} Hz")
    return {"t": t, "x": {c: a[:, i + 1].copy() for i, c in enumerate(stream["channels"])},
            "rate": rate}


def ReadAll(recipe, data):
    runs = []
    for ci, cls in enumerate(recipe.classes):
        folder = pathlib.Path(data) / cls
        first = recipe.streams[recipe.first_required]
        for rid in RunIds(folder, first["file"]):
            streams = {}
            ok = True
            for sname, s in recipe.streams.items():
                p = folder / s["file"].replace("{run}", rid)
                if p.is_file():
                    streams[sname] = ReadStream(p, s)
                elif s["required"]:
                    ok = False
            if ok:
                runs.append({"name": f"{cls}/{rid}", "label": ci, "streams": streams})
    return runs


# ---------------------------------------------------------------- clock, derived, windows
def Clock(recipe, run):
    st = run["streams"].values()
    t0 = max(s["t"][0] for s in st)
    t_end = min(s["t"][-1] for s in st)
    n = int(math.floor((t_end - t0) * recipe.clock_rate)) + 1
    return t0 + np.arange(n) / recipe.clock_rate


def Resample(recipe, run, tk):
    sig, valid = {}, {}
    for sname, s in run["streams"].items():
        t = s["t"]
        # gaps: clock samples strictly inside a sample interval longer than 3 nominal periods
        v = np.ones(len(tk), dtype=bool)
        gaps = np.flatnonzero(np.diff(t) > 3.0 / s["rate"])
        for g in gaps:
            v[(tk > t[g]) & (tk < t[g + 1])] = False
        if recipe.method == "hold":
            idx = np.searchsorted(t, tk, side="right") - 1
        for c, x in s["x"].items():
            sig[c] = np.interp(tk, t, x) if recipe.method == "linear" else x[idx]
            valid[c] = v
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for e in recipe.derived:
            if all(n in sig for n in e.names):
                val = np.asarray(e.Eval(sig), dtype=np.float64)
                if val.ndim == 0:
                    val = np.full(len(tk), float(val))
                v = np.isfinite(val)
                for n in e.names:
                    v = v & valid[n]
                sig[e.name] = np.where(v, val, 0.0)
                valid[e.name] = v
    return sig, valid


def WindowStarts(recipe, n):
    starts, parts = [], []
    for p in range(0, (n + recipe.P - 1) // recipe.P):
        s, e = p * recipe.P, min((p + 1) * recipe.P, n)
        st = np.arange(s, e - recipe.L + 1, recipe.H)
        starts.append(st)
        parts.append(np.full(len(st), p))
    return np.concatenate(starts).astype(np.int64), np.concatenate(parts).astype(np.int64)


# ---------------------------------------------------------------- descriptors
STAT_NAMES = ("mean", "std", "min", "max", "rms", "mav", "wl", "skewness", "kurtosis", "zcr",
              "hjorth_activity", "hjorth_mobility", "hjorth_complexity", "spectral_centroid")


def SafeDiv(a, b):
    out = np.zeros(np.broadcast(a, b).shape)
    np.divide(a, b, out=out, where=b > 0)
    return out


def Power(w, nfft, taper):
    """P_k = |rfft(x - mean, nfft)|^2 / n (docs/descriptors.md), f_k = (k * fs) / nfft."""
    n = w.shape[1]
    xc = w - w.mean(axis=1, keepdims=True)
    if taper == "hann":
        xc = xc * (0.5 - 0.5 * np.cos((2.0 * np.pi * np.arange(n)) / n))
    X = np.fft.rfft(xc, nfft, axis=1)
    return (X.real ** 2 + X.imag ** 2) / n


def BandMask(f, lo, hi, fs):
    m = (f >= lo) & (f < hi)
    if hi == fs / 2:  # a band ending at Nyquist includes the Nyquist bin
        m |= f == hi
    return m


class ChannelWindows:
    """Lazily computed intermediate values of one channel's (num_windows, L) window matrix."""

    def __init__(self, w, fs):
        self.w, self.fs = w, fs
        self.const = np.ptp(w, axis=1) == 0
        self._c = {}

    def Get(self, key):
        if key not in self._c:
            self._c[key] = getattr(self, "_" + key)()
        return self._c[key]

    def _mean(self):
        m = self.w.mean(axis=1)
        return np.where(self.const, self.w[:, 0], m)

    def _d(self):
        return self.w - self.Get("mean")[:, None]

    def _m2(self):
        d = self.Get("d")
        return np.where(self.const, 0.0, np.einsum("ij,ij->i", d, d) / d.shape[1])

    def _dx(self):
        return np.diff(self.w, axis=1)

    def _vdx(self):
        return np.where(self.const, 0.0, self.Get("dx").var(axis=1))

    def _vddx(self):
        return np.where(self.const, 0.0, np.diff(self.Get("dx"), axis=1).var(axis=1))

    def Stat(self, s):
        w = self.w
        n = w.shape[1]
        if s == "mean":
            return self.Get("mean")
        if s == "std":
            return np.sqrt(self.Get("m2"))
        if s == "min":
            return w.min(axis=1)
        if s == "max":
            return w.max(axis=1)
        if s == "rms":
            return np.sqrt(np.einsum("ij,ij->i", w, w) / n)
        if s == "mav":
            return np.abs(w).mean(axis=1)
        if s == "wl":
            return np.abs(self.Get("dx")).sum(axis=1)
        if s == "skewness":
            d, m2 = self.Get("d"), self.Get("m2")
            return SafeDiv((d * d * d).mean(axis=1), m2 ** 1.5)
        if s == "kurtosis":
            d, m2 = self.Get("d"), self.Get("m2")
            d2 = d * d
            return np.where(m2 > 0, SafeDiv((d2 * d2).mean(axis=1), m2 * m2) - 3.0, 0.0)
        if s == "zcr":
            d = self.Get("d")
            z = np.count_nonzero(d[:, 1:] * d[:, :-1] < 0, axis=1) / (n - 1)
            return np.where(self.const, 0.0, z)
        if s == "hjorth_activity":
            return self.Get("m2")
        if s == "hjorth_mobility":
            return np.sqrt(SafeDiv(self.Get("vdx"), self.Get("m2")))
        if s == "hjorth_complexity":
            mob = np.sqrt(SafeDiv(self.Get("vdx"), self.Get("m2")))
            mob_dx = np.sqrt(SafeDiv(self.Get("vddx"), self.Get("vdx")))
            return SafeDiv(mob_dx, mob)
        if s == "spectral_centroid":
            # The statistics block names no nfft: the smallest power of two >= L, no taper.
            nfft = 1 << max(1, (n - 1).bit_length())
            p = self.Spectrum(nfft, "none")
            f = (np.arange(nfft // 2 + 1) * self.fs) / nfft
            return SafeDiv(p @ f, p.sum(axis=1))
        raise KeyError(s)

    def Spectrum(self, nfft, taper):
        key = ("spec", nfft, taper)
        if key not in self._c:
            p = Power(self.w, nfft, taper)
            p[self.const] = 0.0
            self._c[key] = p
        return self._c[key]


def Corr(a, b):
    da = a.Get("d")
    db = b.Get("d")
    sab = np.einsum("ij,ij->i", da, db)
    saa = np.einsum("ij,ij->i", da, da)
    sbb = np.einsum("ij,ij->i", db, db)
    ok = ~(a.const | b.const) & (saa > 0) & (sbb > 0)
    r = np.zeros(len(sab))
    r[ok] = sab[ok] / np.sqrt(saa[ok] * sbb[ok])
    return np.clip(r, -1.0, 1.0)  # np.corrcoef clips to [-1, 1]


def RunFeatures(recipe, run):
    """The windows of one run: metadata and the (num_windows, num_features) matrix."""
    tk = Clock(recipe, run)
    sig, valid = Resample(recipe, run, tk)
    starts, parts = WindowStarts(recipe, len(tk))
    L = recipe.L
    ends = starts + L - 1
    # per-view validity: all clock samples valid and >= 2 native samples of every used stream
    bad = {c: np.concatenate([[0], np.cumsum(~v)]) for c, v in valid.items()}

    def ChannelOk(c):
        if c not in sig:
            return np.zeros(len(starts), dtype=bool)
        return (bad[c][ends + 1] - bad[c][starts]) == 0

    stream_ok = {}
    for sname, s in run["streams"].items():
        lo = np.searchsorted(s["t"], tk[starts], side="left")
        hi = np.searchsorted(s["t"], tk[ends], side="right")
        stream_ok[sname] = (hi - lo) >= 2
    feat_ok = []
    cache_ok = {}
    for needs, name in zip(recipe.feature_needs, recipe.feature_names):
        if needs not in cache_ok:
            cache_ok[needs] = np.logical_and.reduce(
                [stream_ok.get(s, np.zeros(len(starts), dtype=bool)) for s in needs]
                + [np.ones(len(starts), dtype=bool)])
        feat_ok.append(cache_ok[needs])
    # channel validity of a feature: the channels it reads
    chan_ok = {}
    F = np.full((len(starts), len(recipe.feature_names)), np.nan)
    col = 0
    cw = {}

    def Win(c):
        if c not in cw:
            cw[c] = ChannelWindows(sliding_window_view(sig[c], L)[starts], recipe.clock_rate)
        return cw[c]

    for blk in recipe.blocks:
        if blk["kind"] == "stats":
            for c in blk["channels"]:
                for s in blk["stats"]:
                    if c in sig:
                        F[:, col] = Win(c).Stat(s)
                        chan_ok.setdefault(col, ChannelOk(c))
                    col += 1
        elif blk["kind"] == "bands":
            fs = recipe.clock_rate
            f = (np.arange(blk["nfft"] // 2 + 1) * fs) / blk["nfft"]
            masks = np.stack([BandMask(f, lo, hi, fs) for lo, hi in blk["bands"]], axis=1)
            for c in blk["channels"]:
                if c in sig:
                    p = Win(c).Spectrum(blk["nfft"], blk["window"])
                    e = p @ masks.astype(np.float64)
                    if blk["log"]:
                        e = np.log(e + 1e-12)
                    F[:, col:col + len(blk["bands"])] = e
                    for j in range(len(blk["bands"])):
                        chan_ok.setdefault(col + j, ChannelOk(c))
                col += len(blk["bands"])
        else:
            for a, b in blk["pairs"]:
                if a in sig and b in sig:
                    F[:, col] = Corr(Win(a), Win(b))
                    chan_ok.setdefault(col, ChannelOk(a) & ChannelOk(b))
                col += 1
    ok = np.zeros(F.shape, dtype=bool)
    for j in range(F.shape[1]):
        if j in chan_ok:
            ok[:, j] = chan_ok[j] & feat_ok[j]
    F[~ok] = np.nan
    in_view = {}
    for v in recipe.views:
        cols = recipe.view_features[v]
        in_view[v] = ok[:, cols].all(axis=1)
    all_streams = len(run["streams"]) == len(recipe.streams)
    if not all_streams:
        in_view["full"] = np.zeros(len(starts), dtype=bool)
    keep = np.logical_or.reduce([in_view[v] for v in recipe.views])
    return {"run": run["name"], "label": run["label"], "all_streams": all_streams,
            "partition": parts[keep], "start_i": starts[keep], "start_s": tk[starts[keep]],
            "end_s": tk[ends[keep]], "X": F[keep], "in_view": {v: m[keep] for v, m in
                                                                in_view.items()}}


def Extract(recipe, runs):
    per_run = [RunFeatures(recipe, r) for r in runs]
    n = [len(r["start_s"]) for r in per_run]
    W = {
        "run": np.concatenate([[r["run"]] * k for r, k in zip(per_run, n)]).astype(object),
        "run_index": np.concatenate([np.full(k, i) for i, k in enumerate(n)]),
        "label": np.concatenate([np.full(k, r["label"]) for r, k in zip(per_run, n)]),
        "all_streams": np.concatenate([np.full(k, r["all_streams"]) for r, k in zip(per_run, n)]),
        "partition": np.concatenate([r["partition"] for r in per_run]),
        "start_i": np.concatenate([r["start_i"] for r in per_run]),
        "start_s": np.concatenate([r["start_s"] for r in per_run]),
        "end_s": np.concatenate([r["end_s"] for r in per_run]),
        "X": np.concatenate([r["X"] for r in per_run]),
        "in_view": {v: np.concatenate([r["in_view"][v] for r in per_run]) for v in recipe.views},
    }
    return W


# ---------------------------------------------------------------- folds (only without the CLI)
def AssignFolds(recipe, W, view, seed):
    """Seeded folds per docs/recipes.md (the RNG is numpy's, not the C++'s)."""
    k = recipe.folds
    rng = np.random.default_rng(seed)
    m = W["in_view"][view]
    fa = np.full(len(m), -1)
    fb = np.full(len(m), -1)
    keys = W["run_index"] * 1_000_000 + W["partition"]
    for c in range(len(recipe.classes)):
        sel = m & (W["label"] == c)
        parts = np.unique(keys[sel])
        rng.shuffle(parts)
        for j, p in enumerate(parts):  # round-robin, restarting at fold 0 for each class
            fa[sel & (keys == p)] = j % k
    load = np.zeros(k, dtype=np.int64)
    for c in range(len(recipe.classes)):
        sel = m & (W["label"] == c)
        runs = np.unique(W["run_index"][sel])
        rng.shuffle(runs)
        sizes = np.array([np.count_nonzero(sel & (W["run_index"] == r)) for r in runs])
        order = np.argsort(-sizes, kind="stable")  # largest first, ties in the shuffled order
        for r, sz in zip(runs[order], sizes[order]):
            f = int(np.argmin(load))
            fb[sel & (W["run_index"] == r)] = f
            load[f] += sz
    return fa, fb


# ---------------------------------------------------------------- CV and smoothing
def Smooth(recipe, proba, prior, W, idx):
    """Causal smoothing of the test windows idx (sorted by run and start) of one fold."""
    sm = recipe.smoothing
    kind = sm.get("type", "none")
    if kind == "none":
        return proba
    out = np.empty_like(proba)
    C = proba.shape[1]
    if kind == "hmm":
        q = float(sm["switch_probability"])
        T = np.full((C, C), q / (C - 1))
        np.fill_diagonal(T, 1.0 - q)
    s = None
    prev_run, prev_start = None, None
    for j, i in enumerate(idx):
        # docs/recipes.md, Scoring: restart when consecutive test windows of a run are more than
        # one partition apart (training data lies between them).
        fresh = (W["run_index"][i] != prev_run or W["start_i"][i] - prev_start > recipe.P)
        prev_run, prev_start = W["run_index"][i], W["start_i"][i]
        p = proba[j]
        if kind == "ema":
            a = float(sm["alpha"])
            s = p.copy() if fresh else (1.0 - a) * s + a * p
        else:
            # Forward filter from b_{-1} = training class shares, emission p + 1e-3
            # (models/temporal_smoothing.hpp).
            b = prior if fresh else s
            s = (T.T @ b) * (p + 1e-3)
            s = s / s.sum()
        out[j] = s
    return out


def CrossValidate(recipe, X, y, folds, W, trees, seed, threads):
    """Out-of-fold accuracy (pooled over all windows of the view), raw and smoothed."""
    m = folds >= 0
    pred = np.full(len(y), -1)
    spred = np.full(len(y), -1)
    fit_s = 0.0
    for f in range(recipe.folds):
        tr = np.flatnonzero(m & (folds != f))
        te = np.flatnonzero(m & (folds == f))
        if len(te) == 0:
            continue
        rf = RandomForestClassifier(
            n_estimators=trees, n_jobs=threads, random_state=seed,
            max_depth=recipe.model["max_depth"] or None,
            min_samples_split=recipe.model["min_samples_split"],
            min_samples_leaf=recipe.model["min_samples_leaf"],
            max_features=("sqrt" if recipe.model["max_features"] == 0
                          else int(recipe.model["max_features"])))
        t_fit = time.perf_counter()
        rf.fit(X[tr], y[tr])
        fit_s += time.perf_counter() - t_fit
        pr = np.zeros((len(te), len(recipe.classes)))
        pr[:, rf.classes_] = rf.predict_proba(X[te])
        pred[te] = pr.argmax(axis=1)
        prior = np.bincount(y[tr], minlength=len(recipe.classes)) / len(tr)
        prior = np.where(prior > 0, prior, 1e-12)
        order = np.lexsort((W["start_i"][te], W["run_index"][te]))
        te_sorted = te[order]
        sp = Smooth(recipe, pr[order], prior, W, te_sorted)
        spred[te_sorted] = sp.argmax(axis=1)
    acc = float(np.mean(pred[m] == y[m]))
    sacc = float(np.mean(spred[m] == y[m]))
    return acc, sacc, fit_s


# ---------------------------------------------------------------- exported windows CSV
def WriteWindowsCsv(path, recipe, W, folds):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(list(META_COLUMNS) + recipe.feature_names)
        for i in range(len(W["start_s"])):
            row = [W["run"][i], recipe.classes[W["label"][i]], int(W["partition"][i]),
                   repr(float(W["start_s"][i])), repr(float(W["end_s"][i])),
                   int(bool(W["all_streams"][i]))]
            for key in ("fold_a_full", "fold_b_full", "fold_a_required", "fold_b_required"):
                row.append(int(folds[key][i]) if key in folds else -1)
            row += ["" if math.isnan(v) else repr(float(v)) for v in W["X"][i]]
            w.writerow(row)


# ---------------------------------------------------------------- comparison
def Align(W, E, half_period):
    """Index of each exported row in W (matched by run and start time), or a failure message."""
    key = {}
    for i, (r, s) in enumerate(zip(W["run"], W["start_i"])):
        key[(r, int(s))] = i
    t0 = {}
    for r, s, st in zip(W["run"], W["start_i"], W["start_s"]):
        t0.setdefault(r, st - s * (2 * half_period))
    idx = np.full(len(E["run"]), -1)
    problems = []
    for j, (r, st) in enumerate(zip(E["run"], E["start_s"])):
        if r not in t0:
            problems.append(f"exported run {r} has no numpy windows")
            continue
        k = int(round((st - t0[r]) / (2 * half_period)))
        i = key.get((r, k), -1)
        if i < 0 or abs(W["start_s"][i] - st) > half_period:
            problems.append(f"exported window {r} start_s={st} has no numpy counterpart")
        idx[j] = i
    extra = len(W["run"]) - len(set(idx[idx >= 0].tolist()))
    if extra > 0:
        problems.append(f"{extra} numpy windows are not in the exported CSV")
    return idx, problems


def CompareFeatures(recipe, W, E):
    """Max relative differences per feature block; a list of failure messages."""
    failures = []
    if E["features"] != recipe.feature_names:
        a, b = set(E["features"]), set(recipe.feature_names)
        msg = "exported feature columns differ from the recipe's names/order"
        if a != b:
            msg += f": only in CSV {sorted(a - b)[:8]}, only in numpy {sorted(b - a)[:8]}"
        else:
            first = next(i for i, (x, y) in enumerate(zip(E["features"], recipe.feature_names))
                         if x != y)
            msg += (f" (same set, order differs at column {first}: CSV {E['features'][first]!r}"
                    f", numpy {recipe.feature_names[first]!r})")
        failures.append(msg)
        if a != b:
            return {}, failures
    idx, problems = Align(W, E, 0.5 / recipe.clock_rate)
    failures += problems[:10] + ([f"... {len(problems) - 10} more"] if len(problems) > 10 else [])
    ok = idx >= 0
    cols = [recipe.feature_names.index(c) for c in E["features"]]
    A = W["X"][idx[ok]][:, cols]
    B = E["X"][ok]
    blocks = {}
    for j, name in enumerate(E["features"]):
        a, b = A[:, j], B[:, j]
        na, nb = np.isnan(a), np.isnan(b)
        blk = recipe.feature_block[recipe.feature_names.index(name)]
        st = blocks.setdefault(blk, {"max_rel_diff": 0.0, "feature": None, "features": 0,
                                     "values": 0, "empty_mismatch": 0})
        st["features"] += 1
        if np.any(na != nb):
            st["empty_mismatch"] += int(np.count_nonzero(na != nb))
            r = int(np.flatnonzero(na != nb)[0])
            failures.append(f"{name}: empty cell in one side only, e.g. "
                            f"{E['run'][ok][r]} start_s={E['start_s'][ok][r]}")
        both = ~na & ~nb
        if not np.any(both):
            continue
        a, b = a[both], b[both]
        scale = FLOOR_FRACTION * max(np.max(np.abs(a)), np.max(np.abs(b)))
        den = np.maximum(np.maximum(np.abs(a), np.abs(b)), max(scale, 1e-300))
        rel = np.abs(a - b) / den
        st["values"] += int(len(a))
        r = int(np.argmax(rel))
        if rel[r] > st["max_rel_diff"]:
            st["max_rel_diff"], st["feature"] = float(rel[r]), name
        if rel[r] > REL_TOL:
            runs = E["run"][ok][both]
            starts = E["start_s"][ok][both]
            failures.append(f"{name}: relative difference {rel[r]:.3g} > {REL_TOL} "
                            f"({int(np.count_nonzero(rel > REL_TOL))} windows), worst "
                            f"{runs[r]} start_s={starts[r]}: numpy {a[r]!r}, Underfoot {b[r]!r}")
    return blocks, failures


# ---------------------------------------------------------------- machine
def Machine():
    model = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:
        nproc = os.cpu_count()
    return {"nproc": nproc, "cpu_model": model, "platform": platform.platform(),
            "python": platform.python_version()}


def RunCli(args, work):
    exe = pathlib.Path(args.build_dir) / "underfoot"
    result, windows = work / "result.json", work / "windows.csv"
    cmd = [str(exe), "-q", "evaluate", "--recipe", args.recipe, "--data", args.data,
           "--json", str(result), "--export-windows", str(windows)]
    if args.quick:
        cmd.append("--quick")
    if not exe.is_file():
        Log(f"error: {exe} does not exist (build first, or use --no-cli / --windows)")
        sys.exit(2)
    Log("running " + " ".join(cmd))
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        Log(p.stdout[-2000:] + p.stderr[-4000:])
        Log(f"error: {exe} exited with {p.returncode} (output above)")
        sys.exit(2)
    return json.loads(result.read_text()), windows, wall


def Num(d, *path):
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", default="build/release")
    ap.add_argument("--data", default="../shared/data/borealtc_husky")
    ap.add_argument("--recipe", default="recipes/borealtc.toml")
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_TREES} trees, {QUICK_REPETITIONS} repetition (as the CLI's --quick)")
    ap.add_argument("--out", default="bench/results/borealtc.json")
    ap.add_argument("--work-dir", help="where the CLI writes result.json and windows.csv "
                    "(default: a temporary directory, removed at the end)")
    ap.add_argument("--no-cli", action="store_true",
                    help="numpy side only, with its own seeded folds (no comparison)")
    ap.add_argument("--windows", help="use this exported CSV instead of running the CLI "
                    "(with --result for its JSON)")
    ap.add_argument("--result", help="the CLI's result JSON belonging to --windows")
    ap.add_argument("--trees", type=int, help="override the number of trees (testing only; "
                    "the timings are then not comparable)")
    ap.add_argument("--numpy-export", help="write the numpy windows in the exported format")
    args = ap.parse_args()

    recipe = Recipe(args.recipe)
    trees = QUICK_TREES if args.quick else int(recipe.model["num_trees"])
    if args.trees:
        trees = args.trees
    reps = QUICK_REPETITIONS if args.quick else recipe.repetitions
    threads = 2  # RandomForestClassifier(n_jobs=2), the recipe's default thread count
    # Without --work-dir the CLI's files go to a directory removed when the bench ends.
    scratch = None if args.work_dir else tempfile.TemporaryDirectory(prefix="borealtc_")
    work = pathlib.Path(args.work_dir or scratch.name)
    work.mkdir(parents=True, exist_ok=True)

    cli, exported, cli_wall = None, None, None
    if args.windows:
        exported = pathlib.Path(args.windows)
        cli = json.loads(pathlib.Path(args.result).read_text()) if args.result else None
    elif not args.no_cli:
        cli, exported, cli_wall = RunCli(args, work)

    # ---- numpy / sklearn side
    t = time.perf_counter()
    runs = ReadAll(recipe, args.data)
    t_read = time.perf_counter() - t
    Log(f"numpy: read {len(runs)} runs in {t_read:.3f} s")
    t = time.perf_counter()
    W = Extract(recipe, runs)
    t_feat = time.perf_counter() - t
    Log(f"numpy: {len(W['start_s'])} windows x {len(recipe.feature_names)} features "
        f"in {t_feat:.3f} s")

    E = None
    folds = {}
    if exported is not None:
        E = ReadWindowsCsv(exported)
        idx, problems = Align(W, E, 0.5 / recipe.clock_rate)
        for key in META_COLUMNS[6:]:
            folds[key] = np.full(len(W["start_s"]), -1)
            folds[key][idx[idx >= 0]] = E[key][idx >= 0]
    else:
        for v in recipe.views:
            folds[f"fold_a_{v}"], folds[f"fold_b_{v}"] = AssignFolds(recipe, W, v, recipe.seed)
    if args.numpy_export:
        WriteWindowsCsv(args.numpy_export, recipe, W, folds)
        Log(f"wrote {args.numpy_export}")

    # ---- feature check (before the CV, so that a mismatch shows at once)
    failures = []
    blocks = {}
    if E is not None:
        blocks, failures = CompareFeatures(recipe, W, E)
        print(f"{'feature block':<14} {'features':>8} {'values':>9} {'max rel diff':>13}  worst")
        for name, st in blocks.items():
            print(f"{name:<14} {st['features']:>8} {st['values']:>9} {st['max_rel_diff']:>13.3g}"
                  f"  {st['feature'] or '-'}", flush=True)
        if failures:
            Log("FEATURES DISAGREE (the CV still runs; exit status 1 at the end):\n  "
                + "\n  ".join(failures))

    y = W["label"]
    acc = {}
    t_fit_total = 0.0
    t = time.perf_counter()
    for v in recipe.views:
        X = W["X"][:, recipe.view_features[v]]
        for p in PROTOCOLS:
            t_vp = time.perf_counter()
            raws, smooths = [], []
            for r in range(reps):
                if r == 0:
                    fcol = folds[f"fold_{p}_{v}"]
                else:  # later repetitions: own seeded folds (the CSV holds repetition 0 only)
                    fa, fb = AssignFolds(recipe, W, v, recipe.seed + r)
                    fcol = fa if p == "a" else fb
                fcol = np.where(W["in_view"][v], fcol, -1)
                a, s, fit_s = CrossValidate(recipe, np.nan_to_num(X), y, fcol, W, trees,
                                            recipe.model["seed"] + r, threads)
                t_fit_total += fit_s
                raws.append(a)
                smooths.append(s)
            acc[(v, p)] = {"accuracy": float(np.mean(raws)), "smoothed_accuracy":
                           float(np.mean(smooths)), "windows": int(np.count_nonzero(fcol >= 0)),
                           "cv_s": time.perf_counter() - t_vp}
            Log(f"sklearn: view {v} protocol ({p}): accuracy {acc[(v, p)]['accuracy']:.4f}, "
                f"smoothed {acc[(v, p)]['smoothed_accuracy']:.4f}")
    t_cv = time.perf_counter() - t
    # fit_s: the random-forest fits alone (inside cv_s), summed over views, protocols and folds.
    numpy_timing = {"read_s": t_read, "features_s": t_feat, "fit_s": t_fit_total, "cv_s": t_cv,
                    "total_s": t_read + t_feat + t_cv}

    und = {}
    if cli is not None:
        und["timing"] = cli.get("timing", {})
        if cli_wall is not None:
            und["timing"]["wall_s"] = cli_wall
        fits = [Num(cli, "views", v, "protocols", p, "fit_seconds") for v in recipe.views for p in PROTOCOLS]
        if fits and all(isinstance(f, (int, float)) for f in fits):
            und["timing"]["fit_s"] = float(sum(fits))
    ratios = {}
    for k in ("read_s", "features_s", "fit_s", "cv_s", "total_s"):
        u = Num(und, "timing", k)
        if isinstance(u, (int, float)) and u > 0:
            ratios[k] = numpy_timing[k] / u

    print(f"\n{'':<18}{'numpy/sklearn':>14}{'Underfoot':>11}{'ratio':>8}")
    for k in ("read_s", "features_s", "fit_s", "cv_s", "total_s"):
        u = Num(und, "timing", k)
        print(f"{k:<18}{numpy_timing[k]:>14.3f}"
              f"{(f'{u:.3f}' if isinstance(u, (int, float)) else '-'):>11}"
              f"{(f'{ratios[k]:.1f}x' if k in ratios else '-'):>8}")
    print(f"\n{'view/protocol':<18}{'sklearn':>9}{'smoothed':>10}{'Underfoot':>11}{'smoothed':>10}"
          f"{'diff pts':>10}")
    accuracy = {}
    for (v, p), a in acc.items():
        ua = Num(cli, "views", v, "protocols", p, "accuracy")
        us = Num(cli, "views", v, "protocols", p, "smoothed_accuracy")
        accuracy.setdefault(v, {})[p] = {"sklearn": a, "underfoot": {
            "accuracy": ua, "smoothed_accuracy": us}}
        d = f"{100 * (ua - a['accuracy']):+.1f}" if isinstance(ua, (int, float)) else "-"
        print(f"{v + ' (' + p + ')':<18}{a['accuracy']:>9.4f}{a['smoothed_accuracy']:>10.4f}"
              f"{(f'{ua:.4f}' if isinstance(ua, (int, float)) else '-'):>11}"
              f"{(f'{us:.4f}' if isinstance(us, (int, float)) else '-'):>10}{d:>10}")
        if isinstance(ua, (int, float)) and abs(ua - a["accuracy"]) > 0.05:
            Log(f"warning: view {v} protocol ({p}): Underfoot accuracy {ua:.4f} differs from "
                f"sklearn's {a['accuracy']:.4f} by more than 5 points")

    doc = {
        "generator": "bench/compare_borealtc.py",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "recipe": str(args.recipe), "data": str(args.data), "quick": bool(args.quick),
        "trees": trees, "repetitions": reps, "n_jobs": threads,
        "runs": len(runs), "windows": int(len(W["start_s"])),
        "features": len(recipe.feature_names),
        "machine": Machine(),
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__,
                     "sklearn": sklearn.__version__},
        "timing": {"numpy_sklearn": numpy_timing, "underfoot": und.get("timing")},
        "ratios_numpy_over_underfoot": ratios,
        "accuracy": accuracy,
        "feature_check": {"rel_tol": REL_TOL, "floor_fraction_of_column_max": FLOOR_FRACTION,
                          "compared": E is not None, "blocks": blocks, "failures": failures,
                          "passed": E is not None and not failures},
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    Log(f"wrote {out}")
    if failures:
        Log("FEATURES DISAGREE between numpy and Underfoot:\n  " + "\n  ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
