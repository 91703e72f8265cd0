#!/usr/bin/python3
"""Writes tests/fixtures/impact_pad_features.json: numpy/scipy reference values of the 81 impact-pad
features of src/features/include/underfoot/features/impact_pad_features.hpp (ImpactFeatureComputer::Compute).

Run with Debian's interpreter (it has numpy and scipy):
    /usr/bin/python3 tools/make_impact_pad_fixture.py [--out tests/fixtures/impact_pad_features.json]

The segments are synthetic and deterministic: closed-form sums of sines with incommensurate
frequencies, acoustic tones whose amplitude grows linearly in time (so the rest after the contact
differs from the rest before it), a linear drift per tactile cell, a smooth load bump during the
contact and a pseudo-noise sin(k * k * m + phase) of the frame index k; no random generator, so
tests/features/impact_pad_features_test.cpp rebuilds the very same frames from the parameters
stored in the fixture. Every sample is evaluated in float64 with the C library's sin/exp (Python's
math module, the functions std::sin/std::exp call), operation by operation in the order the C++
test uses, then rounded to float32 as the frames store it and read back as float64.

The features are computed here from the header comments of impact_pad_features.hpp and the
definitions of window_descriptors.hpp, with numpy/scipy, not by transcribing the C++:
  rest/contact   a frame is in the contact when onset_s <= t < offset_s + 1 / slow_rate_hz (the
                 contact lasts until the slow frame after the last active one), otherwise at rest;
  tactile        heel cells 6..11, each minus np.polyfit(t_rest, x_rest, 1) evaluated at every t;
                 max, min, value at np.argmax of the sum of the six detrended cells, mean, np.var,
                 scipy.stats.skew(bias=True), scipy.stats.kurtosis(fisher=True, bias=True); the
                 sum's max, min, and t80 = first t >= onset_s with sum >= rise_fraction * max,
                 minus onset_s;
  acoustic       scipy.signal.butter(2, fc, 'highpass', fs=fs) + scipy.signal.lfilter from zero
                 state over the whole segment; zcr of the contact part (sign changes of x - mean,
                 / (n - 1)); scipy.signal.welch (hann, nperseg = nfft, 50 % overlap, detrend=False,
                 density) of each contiguous piece, the rest pieces averaged with weights = their
                 number of Welch segments; P = max(P_contact - P_rest, 0); six band energies
                 sum(P[k] * df) over lo <= f_k < hi, as log10(E + band_floor);
  accelerometer  each axis minus its mean over the rest frames before the onset; zcr of np.diff,
                 max, min, sum, mean, np.var over the segment;
  capacitive     minus its mean over the fast rest frames before the onset; mean, np.var of the
                 contact part; nine band energies of the contact part's Welch PSD (no subtraction).
A piece shorter than nfft is one Welch segment of its own length zero-padded to nfft (scipy:
nperseg = len(piece), nfft = nfft), as the header documents.

Feature names: the fixture is keyed by the names ImpactPadFeatureNames() returns, which are built
from the DEFAULT config's band edges whatever the config (so "acoustic.band_4096_8192" is here the
1024-2048 Hz band); "bands_hz" gives the edges each band feature really covers.
Floats are written by json (repr), so they parse back to the same doubles.
"""
import argparse
import json
import math
import pathlib
import warnings

import numpy as np
import scipy
import scipy.signal
import scipy.stats

# The feature configuration (ImpactPadFeatureConfig fields that differ from the defaults, plus the
# ones the features use). A small fast rate keeps the C++ test cheap.
CONFIG = {
    "slow_rate_hz": 38.0,
    "fast_rate_hz": 16384.0,
    "acoustic_highpass_hz": 500.0,
    "nfft": 512,
    "acoustic_first_band_hz": 1024.0,
    "band_width_hz": 1024.0,
    "band_hop_hz": 512.0,
    "band_floor": 1e-12,
    "rise_fraction": 0.8,
}
# The defaults the C++ names are built from (ImpactPadFeatureConfig{}).
DEFAULT_NAMING = {"acoustic_first_band_hz": 4096.0, "band_width_hz": 4096.0, "band_hop_hz": 2048.0}
ACOUSTIC_BANDS = 6
CAPACITIVE_BANDS = 9
HEEL_FIRST_CELL = 6
CELLS = 12

# Formula parameters (the C++ test reads them from the fixture).
FORMULA = {
    "t0_s": 3.0,
    "tactile": {
        "base_kpa": 101.325, "cell_step_kpa": 0.15,
        "drift_step_kpa_per_s": 0.02, "drift_center_cell": 5.5,
        "noise_kpa": 0.004, "noise_mult": 0.7,
        # load amplitude and skew factor g of each of the 12 cells: load = L * env * (1 + g (2u - 1))
        "load_kpa": [1.2, 0.8, 1.5, 0.6, 1.0, 0.9, 4.0, 5.5, 7.0, 6.2, 4.8, 3.1],
        "load_skew": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -0.3, 0.0, 0.2, 0.45, 0.6],
    },
    "accel": {
        "base_g": [0.03, -0.02, 0.98],
        "wobble_g": 0.004, "wobble_hz": [1.3, 2.0, 2.7],
        "noise_g": 0.002, "noise_mult": 0.7, "noise_phase": 3.0,
        "pulse_g": [0.4, -0.25, 1.2], "pulse_delay_s": 0.1, "pulse_width_s": 0.05, "pulse_hz": 9.0,
        "load_g": [0.05, 0.02, -0.1],
    },
    "temperature": {"base_c": 21.5, "slope_c_per_s": 0.05},
    "acoustic": {
        "hum": [60.0, 0.05, 0.0],
        "noise_amp": 0.004, "noise_mult": 0.7, "noise_phase": 0.0,
        # [frequency Hz, amplitude, phase] always present (rest noise) / times env (contact)
        "rest_tones": [[2345.6, 0.003, 0.5], [3710.3, 0.002, 1.1]],
        # [frequency Hz, amplitude per second, phase]: amplitude * (t - t0), so the rest after the
        # contact is louder than the rest before it (the noise spectrum depends on how the two
        # rest pieces are averaged)
        "ramp_tones": [[2650.3, 0.02, 0.3], [4100.7, 0.015, 0.9]],
        "contact_tones": [[1290.7, 0.1, 0.0], [1811.3, 0.08, 0.37], [2403.9, 0.06, 0.74],
                          [2897.1, 0.07, 1.11], [3402.3, 0.05, 1.48], [3911.9, 0.06, 1.85],
                          [4407.7, 0.04, 2.22], [5600.3, 0.03, 2.59]],
        "burst_amp": 0.01, "burst_mult": 1.3, "burst_phase": 0.4,
    },
    "capacitive": {
        "base": 0.31, "drift_per_s": 0.002, "mains": [50.0, 0.0008, 0.2],
        "noise_amp": 0.0004, "noise_mult": 0.7, "noise_phase": 2.0,
        "rest_tones": [[1234.5, 0.0003, 0.0]],
        "contact_step": 0.06,
        "contact_tones": [[317.3, 0.004, 0.0], [1021.7, 0.003, 0.4], [1711.1, 0.0025, 0.0],
                          [2309.9, 0.002, 0.0], [2811.3, 0.002, 0.0], [3517.7, 0.0015, 0.0],
                          [4013.3, 0.0015, 0.0], [4711.9, 0.001, 0.0]],
    },
}

# Segments: slow frame i at t0 + i / slow_rate (i = 0 .. end_index), fast frame j at
# t0 + j / fast_rate up to end_s; onset_s and offset_s are slow frame times (as the stream
# reports them: offset_s is the last active frame). "main" has every piece longer than nfft;
# "main" has rest pieces of unequal length (49 and 27 Welch segments), so weighting the rest
# pieces by their segments differs from a plain average of their spectra; "short_contact" has a
# one-frame contact (431 fast samples < nfft: the own-window Welch path).
# Both offsets are chosen where t(offset + 1) >= t(offset) + 1 / slow_rate holds in float64, so
# the frame after the offset is at rest under the documented definition (see the report on
# rounding at that boundary).
CASES = [
    {"name": "main", "onset_index": 30, "offset_index": 58, "end_index": 76},
    {"name": "short_contact", "onset_index": 30, "offset_index": 30, "end_index": 76},
]


def FeatureNames():
    names = []
    for c in range(6):
        for s in ("max", "min", "at_sum_peak", "mean", "var", "skew", "kurt"):
            names.append(f"tactile.heel{c + 1}.{s}")
    names += ["tactile.sum.max", "tactile.sum.min", "tactile.sum.t80_s", "acoustic.zcr"]
    d = DEFAULT_NAMING
    for b in range(ACOUSTIC_BANDS):
        lo = d["acoustic_first_band_hz"] + b * d["band_hop_hz"]
        names.append(f"acoustic.band_{lo:.0f}_{lo + d['band_width_hz']:.0f}")
    for axis in ("x", "y", "z"):
        for s in ("dzcr", "max", "min", "sum", "mean", "var"):
            names.append(f"accel.{axis}.{s}")
    names += ["cap.mean", "cap.var"]
    for b in range(CAPACITIVE_BANDS):
        lo = b * d["band_hop_hz"]
        names.append(f"cap.band_{lo:.0f}_{lo + d['band_width_hz']:.0f}")
    assert len(names) == 81
    return names


def AcousticBands(c):
    return [[c["acoustic_first_band_hz"] + b * c["band_hop_hz"],
             c["acoustic_first_band_hz"] + b * c["band_hop_hz"] + c["band_width_hz"]]
            for b in range(ACOUSTIC_BANDS)]


def CapacitiveBands(c):
    return [[b * c["band_hop_hz"], b * c["band_hop_hz"] + c["band_width_hz"]] for b in range(CAPACITIVE_BANDS)]


# ---------------------------------------------------------------------------------------------
# The synthetic segment (mirrored operation by operation in the C++ test)

def F32(v):
    return float(np.float32(v))


class Shape:
    """Contact envelope env(t) = sin(pi u)^2 for 0 < u < 1, u = (t - cs) / (ce - cs), else 0."""

    def __init__(self, onset_s, offset_s, slow_rate):
        self.cs = onset_s
        self.ce = offset_s + 1.0 / slow_rate
        self.span = self.ce - self.cs

    def u(self, t):
        return (t - self.cs) / self.span

    def env(self, t):
        u = self.u(t)
        if u <= 0.0 or u >= 1.0:
            return 0.0
        s = math.sin(math.pi * u)
        return s * s


def Tones(tones, t, two_pi):
    acc = 0.0
    for f, a, ph in tones:
        acc += a * math.sin(two_pi * f * t + ph)
    return acc


def RampTones(tones, t, t0, two_pi):
    acc = 0.0
    for f, a, ph in tones:
        acc += a * (t - t0) * math.sin(two_pi * f * t + ph)
    return acc


def Generate(case, formula, tactile_load=True, tactile_noise=True):
    """Returns (slow dict of arrays, fast dict of arrays, view times)."""
    c = CONFIG
    t0 = formula["t0_s"]
    sr, fr = c["slow_rate_hz"], c["fast_rate_hz"]
    two_pi = 2.0 * math.pi
    onset_s = t0 + case["onset_index"] / sr
    offset_s = t0 + case["offset_index"] / sr
    end_s = t0 + case["end_index"] / sr
    shape = Shape(onset_s, offset_s, sr)
    tp, ac, tm = formula["tactile"], formula["accel"], formula["temperature"]
    ns = case["end_index"] + 1
    slow_t = np.empty(ns)
    cells = np.empty((ns, CELLS))
    accel = np.empty((ns, 3))
    temp = np.empty(ns)
    for i in range(ns):
        t = t0 + i / sr
        slow_t[i] = t
        e = shape.env(t)
        u = shape.u(t)
        k = float(i)
        for cell in range(CELLS):
            v = tp["base_kpa"] + tp["cell_step_kpa"] * cell
            v += tp["drift_step_kpa_per_s"] * (cell - tp["drift_center_cell"]) * (t - t0)
            if tactile_load:
                v += tp["load_kpa"][cell] * e * (1.0 + tp["load_skew"][cell] * (2.0 * u - 1.0))
            if tactile_noise:
                v += tp["noise_kpa"] * math.sin(k * k * tp["noise_mult"] + cell)
            cells[i, cell] = F32(v)
        for a in range(3):
            d = (t - (onset_s + ac["pulse_delay_s"])) / ac["pulse_width_s"]
            v = ac["base_g"][a]
            v += ac["wobble_g"] * math.sin(two_pi * ac["wobble_hz"][a] * t + a)
            v += ac["noise_g"] * math.sin(k * k * ac["noise_mult"] + ac["noise_phase"] + a)
            v += ac["pulse_g"][a] * math.exp(-(d * d)) * math.sin(two_pi * ac["pulse_hz"] * (t - onset_s))
            v += ac["load_g"][a] * e
            accel[i, a] = F32(v)
        temp[i] = F32(tm["base_c"] + tm["slope_c_per_s"] * (t - t0))
    ap, cp = formula["acoustic"], formula["capacitive"]
    nf = int(round((end_s - t0) * fr)) + 1
    while t0 + (nf - 1) / fr > end_s:
        nf -= 1
    fast_t = np.empty(nf)
    acoustic = np.empty(nf)
    capacitive = np.empty(nf)
    for j in range(nf):
        t = t0 + j / fr
        fast_t[j] = t
        e = shape.env(t)
        k = float(j)
        hum_f, hum_a, hum_ph = ap["hum"]
        v = hum_a * math.sin(two_pi * hum_f * t + hum_ph)
        v += ap["noise_amp"] * math.sin(k * k * ap["noise_mult"] + ap["noise_phase"])
        v += Tones(ap["rest_tones"], t, two_pi)
        v += RampTones(ap["ramp_tones"], t, t0, two_pi)
        v += e * Tones(ap["contact_tones"], t, two_pi)
        v += e * ap["burst_amp"] * math.sin(k * k * ap["burst_mult"] + ap["burst_phase"])
        acoustic[j] = F32(v)
        mf, ma, mph = cp["mains"]
        v = cp["base"] + cp["drift_per_s"] * (t - t0)
        v += ma * math.sin(two_pi * mf * t + mph)
        v += cp["noise_amp"] * math.sin(k * k * cp["noise_mult"] + cp["noise_phase"])
        v += Tones(cp["rest_tones"], t, two_pi)
        v += e * (cp["contact_step"] + Tones(cp["contact_tones"], t, two_pi))
        capacitive[j] = F32(v)
    view = {"start_s": t0, "onset_s": onset_s, "offset_s": offset_s, "end_s": end_s}
    return ({"t": slow_t, "cells": cells, "accel": accel, "temp": temp},
            {"t": fast_t, "acoustic": acoustic, "capacitive": capacitive}, view)


# ---------------------------------------------------------------------------------------------
# The reference features

def Zcr(x):
    """window_descriptors.hpp: #{i : (x_i - mean)(x_{i-1} - mean) < 0} / (n - 1)."""
    d = x - np.mean(x)
    return float(np.count_nonzero(d[1:] * d[:-1] < 0) / (len(x) - 1)), float(np.min(np.abs(d)))


def Moments(x):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        return (float(np.max(x)), float(np.min(x)), float(np.mean(x)), float(np.var(x)),
                float(scipy.stats.skew(x, bias=True)), float(scipy.stats.kurtosis(x, fisher=True, bias=True)))


def Pieces(mask):
    """Contiguous runs [begin, end) of equal mask values, with the value."""
    runs = []
    i = 0
    n = len(mask)
    while i < n:
        j = i
        while j < n and mask[j] == mask[i]:
            j += 1
        runs.append((i, j, bool(mask[i])))
        i = j
    return runs


def Welch(x, fs, nfft):
    """One-sided density and the number of Welch segments; a piece shorter than nfft is one
    segment of its own length (Hann of that length) zero-padded to nfft."""
    n = len(x)
    if n < 2:
        return None, 0
    if n >= nfft:
        nperseg, noverlap = nfft, nfft // 2
        segments = (n - nfft) // (nfft // 2) + 1
    else:
        nperseg, noverlap = n, 0
        segments = 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        f, p = scipy.signal.welch(x, fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap, nfft=nfft,
                                  detrend=False, return_onesided=True, scaling="density", average="mean")
    return (f, p), segments


def SpectraOf(x, in_contact, fs, nfft):
    """Welch PSD of the contact run(s) and of the rest runs, each run separately, averaged with
    weights = number of segments."""
    acc = {True: np.zeros(nfft // 2 + 1), False: np.zeros(nfft // 2 + 1)}
    count = {True: 0, False: 0}
    freqs = None
    for b, e, contact in Pieces(in_contact):
        r, segs = Welch(x[b:e], fs, nfft)
        if segs == 0:
            continue
        freqs = r[0]
        acc[contact] += segs * r[1]
        count[contact] += segs
    for k in acc:
        if count[k] > 0:
            acc[k] /= count[k]
    return freqs, acc[True], acc[False], count


def BandLogs(f, p, bands, fs, nfft, floor):
    df = fs / nfft
    out = []
    for lo, hi in bands:
        mask = (f >= lo) & (f < hi)
        out.append(float(math.log10(float(np.sum(p[mask] * df)) + floor)))
    return out


def Features(slow, fast, view, notes):
    c = CONFIG
    fs, nfft = c["fast_rate_hz"], c["nfft"]
    onset, contact_end = view["onset_s"], view["offset_s"] + 1.0 / c["slow_rate_hz"]
    st, ft = slow["t"], fast["t"]
    slow_contact = (st >= onset) & (st < contact_end)
    fast_contact = (ft >= onset) & (ft < contact_end)
    slow_rest = ~slow_contact
    out = []
    # --- tactile
    heel = slow["cells"][:, HEEL_FIRST_CELL:HEEL_FIRST_CELL + 6]
    detrended = np.empty_like(heel)
    for h in range(6):
        coef = np.polyfit(st[slow_rest], heel[slow_rest, h], 1)
        detrended[:, h] = heel[:, h] - np.polyval(coef, st)
    total = detrended.sum(axis=1)
    peak = int(np.argmax(total))
    for h in range(6):
        mx, mn, mean, var, skew, kurt = Moments(detrended[:, h])
        out += [mx, mn, float(detrended[peak, h]), mean, var, skew, kurt]
    smax, smin = float(np.max(total)), float(np.min(total))
    t80 = 0.0
    if smax > 0:
        hit = np.nonzero((st >= onset) & (total >= c["rise_fraction"] * smax))[0]
        if len(hit):
            t80 = float(st[hit[0]] - onset)
    out += [smax, smin, t80]
    # --- acoustic
    b, a = scipy.signal.butter(2, c["acoustic_highpass_hz"], "highpass", fs=fs)
    y = scipy.signal.lfilter(b, a, fast["acoustic"])
    zcr, margin = Zcr(y[fast_contact])
    notes["acoustic_zcr_min_abs_deviation"] = margin
    out.append(zcr)
    f, pc, pn, count = SpectraOf(y, fast_contact, fs, nfft)
    notes["acoustic_welch_segments"] = {"contact": count[True], "rest": count[False]}
    clamped = np.maximum(pc - pn, 0.0)
    bands = AcousticBands(c)
    for lo, hi in bands:
        mask = (f >= lo) & (f < hi)
        notes.setdefault("acoustic_band_clamped_bins", []).append(int(np.count_nonzero(pc[mask] <= pn[mask])))
        notes.setdefault("acoustic_band_rest_over_contact", []).append(float(np.sum(pn[mask]) / np.sum(pc[mask])))
    out += BandLogs(f, clamped, bands, fs, nfft, c["band_floor"])
    # --- accelerometer
    before = st < onset
    for axis in range(3):
        x = slow["accel"][:, axis]
        x = x - np.mean(x[before])
        dz, margin = Zcr(np.diff(x))
        notes.setdefault("accel_dzcr_min_abs_deviation", []).append(margin)
        dx = np.diff(x)
        notes.setdefault("accel_dzcr_sign_changes_of_dx_itself", []).append(
            float(np.count_nonzero(dx[1:] * dx[:-1] < 0) / (len(dx) - 1)))
        out += [dz, float(np.max(x)), float(np.min(x)), float(np.sum(x)), float(np.mean(x)), float(np.var(x))]
    # --- capacitive
    x = fast["capacitive"]
    x = x - np.mean(x[ft < onset])
    xc = x[fast_contact]
    out += [float(np.mean(xc)), float(np.var(xc))]
    f, pc, _, count = SpectraOf(x, fast_contact, fs, nfft)
    notes["capacitive_welch_segments"] = {"contact": count[True], "rest": count[False]}
    out += BandLogs(f, pc, CapacitiveBands(c), fs, nfft, c["band_floor"])
    assert len(out) == 81
    for v in out:
        assert math.isfinite(v)
    return out


def Checks(slow, fast):
    """Sums and a few samples of the generated frames, so the C++ test can tell a generation
    mismatch from a feature mismatch."""
    sample_slow = list(range(0, len(slow["t"]), 7))
    sample_fast = list(range(0, len(fast["t"]), 997))
    return {
        "slow_frames": len(slow["t"]), "fast_frames": len(fast["t"]),
        "sum_tactile": float(np.sum(slow["cells"])), "sum_accel": float(np.sum(slow["accel"])),
        "sum_acoustic": float(np.sum(fast["acoustic"])), "sum_abs_acoustic": float(np.sum(np.abs(fast["acoustic"]))),
        "sum_capacitive": float(np.sum(fast["capacitive"])),
        "slow_samples": [{"i": i, "tactile_kpa": [float(v) for v in slow["cells"][i]],
                          "accel_g": [float(v) for v in slow["accel"][i]]} for i in sample_slow],
        "fast_samples": [{"j": j, "acoustic": float(fast["acoustic"][j]), "capacitive": float(fast["capacitive"][j])}
                         for j in sample_fast],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent.parent
                                         / "tests" / "fixtures" / "impact_pad_features.json"))
    args = ap.parse_args()
    names = FeatureNames()
    cases = []
    for case in CASES:
        slow, fast, view = Generate(case, FORMULA)
        notes = {}
        values = Features(slow, fast, view, notes)
        # Raw (un-preprocessed) segment variances: the white-noise corruption draws with these.
        raw_var = {"tactile": [float(np.var(slow["cells"][:, HEEL_FIRST_CELL + h])) for h in range(6)],
                   "accel": [float(np.var(slow["accel"][:, a])) for a in range(3)],
                   "capacitive": float(np.var(fast["capacitive"])),
                   "acoustic": float(np.var(fast["acoustic"]))}
        cases.append({**case, "view": view, "features": dict(zip(names, values)), "raw_var": raw_var,
                      "generation_check": Checks(slow, fast), "notes": notes})
        print(f"{case['name']}: {len(slow['t'])} slow, {len(fast['t'])} fast frames; {notes}")
    # Drift alone: no load, no noise on the tactile cells (the other sensors as in "main").
    slow, fast, view = Generate(CASES[0], FORMULA, tactile_load=False, tactile_noise=False)
    notes = {}
    drift_values = Features(slow, fast, view, notes)
    doc = {
        "generator": "tools/make_impact_pad_fixture.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "config": CONFIG,
        "bands_hz": {"acoustic": AcousticBands(CONFIG), "capacitive": CapacitiveBands(CONFIG)},
        "formula": FORMULA,
        "names": names,
        "cases": cases,
        "tactile_drift_only": {"case": CASES[0]["name"], "features": dict(zip(names[:45], drift_values[:45]))},
    }
    out = pathlib.Path(args.out)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out} ({len(cases)} cases)")


if __name__ == "__main__":
    main()
