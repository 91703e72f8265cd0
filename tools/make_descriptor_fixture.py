#!/usr/bin/python3
"""Writes tests/fixtures/window_descriptors.json: numpy/scipy reference values of the window
descriptors of src/features/include/underfoot/features/window_descriptors.hpp.

Run with Debian's interpreter (it has numpy and scipy):
    /usr/bin/python3 tools/make_descriptor_fixture.py [--out tests/fixtures/window_descriptors.json]

Seeded signals (white noise; sine + noise on a 9.8 offset as an accelerometer axis; a short 11-sample
wheel window; a constant window; an exact ramp; a skewed exponential window; a 2048-sample acoustic
window at 22.05 kHz). For each: mean, np.std, min, max, rms, mav, waveform length,
scipy.stats.skew(bias=True), scipy.stats.kurtosis(fisher=True, bias=True), the zero-crossing rate of
the mean-removed window, Hjorth activity/mobility/complexity from np.var and np.diff, and for several
spectral configurations the power spectrum P_k = |np.fft.rfft(x', nfft)|^2 / n (x' mean-removed,
optionally times the periodic Hann window), band energies and the spectral centroid. Plus Pearson
correlations from np.corrcoef. Where the C++ library defines a value numpy leaves undefined or noisy
(a constant window: std, shape statistics, Hjorth, spectrum all 0; zero variances: ratio 0), the
fixture holds the documented convention, and the script says which entries it overrode.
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

SEED = 20240917


def Hann(n):
    """Periodic Hann as the C++ computes it: 0.5 - 0.5 cos((2 pi i) / n)."""
    w = 0.5 - 0.5 * np.cos((2.0 * np.pi * np.arange(n)) / n)
    ref = scipy.signal.get_window("hann", n)  # periodic (fftbins=True), periodogram's window
    assert np.max(np.abs(w - ref)) < 1e-15, "Hann formula differs from scipy's"
    return w


def Spectrum(x, fs, nfft, window):
    n = len(x)
    xc = x - x.mean()  # scipy.signal.periodogram detrend='constant'
    if window == "hann":
        xc = xc * Hann(n)
    p = np.abs(np.fft.rfft(xc, nfft)) ** 2 / n
    f = np.arange(nfft // 2 + 1) * fs / nfft  # (k * fs) / nfft, the C++ order of operations
    return f, p


def BandEnergies(f, p, fs, bands):
    out = []
    for lo, hi in bands:
        mask = (f >= lo) & (f < hi)
        if hi == fs / 2:  # a band ending at Nyquist includes the Nyquist bin
            mask |= f == hi
        out.append(float(np.sum(p[mask])))
    return out


def Hjorth(x):
    dx = np.diff(x)
    ddx = np.diff(dx)
    vx = float(np.var(x))
    vdx = float(np.var(dx))
    vddx = float(np.var(ddx)) if len(ddx) else 0.0
    mobility = math.sqrt(vdx / vx) if vx > 0 else 0.0
    mobility_dx = math.sqrt(vddx / vdx) if vdx > 0 else 0.0
    complexity = mobility_dx / mobility if mobility > 0 else 0.0
    return vx, mobility, complexity


def Stats(x):
    n = len(x)
    d = x - x.mean()
    activity, mobility, complexity = Hjorth(x)
    with warnings.catch_warnings():
        # scipy warns (and returns nan) for the constant window; the convention below replaces it.
        warnings.simplefilter("ignore", RuntimeWarning)
        skewness = float(scipy.stats.skew(x, bias=True))
        kurtosis = float(scipy.stats.kurtosis(x, fisher=True, bias=True))
    s = {
        "mean": float(np.mean(x)),
        "std": float(np.std(x)),
        "min": float(np.min(x)),
        "max": float(np.max(x)),
        "rms": float(np.sqrt(np.mean(x * x))),
        "mav": float(np.mean(np.abs(x))),
        "wl": float(np.sum(np.abs(np.diff(x)))),
        "skewness": skewness,
        "kurtosis": kurtosis,
        "zcr": float(np.count_nonzero(d[1:] * d[:-1] < 0) / (n - 1)),
        "hjorth_activity": activity,
        "hjorth_mobility": mobility,
        "hjorth_complexity": complexity,
    }
    overridden = []
    if np.ptp(x) == 0:  # constant window: the documented convention
        for key, value in (("mean", float(x[0])), ("std", 0.0), ("skewness", 0.0),
                           ("kurtosis", 0.0), ("zcr", 0.0), ("hjorth_activity", 0.0),
                           ("hjorth_mobility", 0.0), ("hjorth_complexity", 0.0)):
            if not (s[key] == value):
                overridden.append(f"{key}: numpy {s[key]!r} -> {value!r}")
            s[key] = value
    for key, value in s.items():
        assert math.isfinite(value), f"{key} is not finite"
    return s, overridden


def Signals(rng):
    sig = []
    t100 = np.arange(170) / 100.0
    sig.append(("white_noise", 100.0, rng.normal(0.0, 1.0, 170)))
    sig.append(("sine_offset", 100.0,
                9.8 + 0.7 * np.sin(2 * np.pi * 7.3 * t100 + 0.4)
                + 0.3 * np.sin(2 * np.pi * 21.0 * t100) + 0.05 * rng.normal(size=170)))
    sig.append(("short_wheel", 6.5, 0.5 + 0.02 * rng.normal(size=11)))
    sig.append(("constant", 100.0, np.full(170, 9.81)))
    sig.append(("ramp", 100.0, 3.0 + 0.5 * np.arange(170)))
    sig.append(("skewed", 100.0, rng.exponential(2.0, 170) - 1.0))
    t22 = np.arange(2048) / 22050.0
    sig.append(("acoustic", 22050.0,
                0.2 * np.sin(2 * np.pi * 440.0 * t22) + 0.05 * np.sin(2 * np.pi * 3150.0 * t22)
                + 0.02 * rng.laplace(size=2048)))
    return sig


def SpectralConfigs(name, fs, n):
    if fs == 100.0:
        # 25 Hz is bin 64 of nfft 256: tests the [lo, hi) edge; the top band closes at Nyquist.
        bands = [[0.0, 5.0], [5.0, 10.0], [10.0, 25.0], [25.0, 50.0]]
        return [(256, "rectangular", bands), (256, "hann", bands), (512, "rectangular", bands)]
    if fs == 6.5:
        bands = [[0.0, 1.0], [1.0, 2.0], [2.0, 3.25]]
        return [(16, "rectangular", bands), (32, "hann", bands)]
    if fs == 22050.0:
        bands = [[0.0, 500.0], [500.0, 2000.0], [2000.0, 6000.0], [6000.0, 11025.0]]
        return [(2048, "rectangular", bands), (4096, "hann", bands)]
    raise ValueError(name)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent.parent
                                         / "tests" / "fixtures" / "window_descriptors.json"))
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    windows = []
    by_name = {}
    for name, fs, x in Signals(rng):
        x = np.asarray(x, dtype=np.float64)
        stats, overridden = Stats(x)
        spectral = []
        for nfft, window, bands in SpectralConfigs(name, fs, len(x)):
            f, p = Spectrum(x, fs, nfft, window)
            if np.ptp(x) == 0:
                if np.any(p != 0):
                    overridden.append(f"spectrum nfft={nfft} {window}: numpy max P "
                                      f"{float(p.max())!r} -> 0")
                p = np.zeros_like(p)
            total = float(np.sum(p))
            centroid = float(np.sum(f * p) / total) if total > 0 else 0.0
            spectral.append({
                "nfft": nfft, "window": window, "bands": bands,
                "band_energies": BandEnergies(f, p, fs, bands),
                "centroid": centroid,
                "power": [float(v) for v in p],
            })
        for o in overridden:
            print(f"{name}: convention overrides {o}")
        windows.append({"name": name, "sample_rate_hz": fs, "x": [float(v) for v in x],
                        "stats": stats, "spectral": spectral})
        by_name[name] = x

    def Corr(a, b):
        if np.ptp(a) == 0 or np.ptp(b) == 0:
            return 0.0
        return float(np.corrcoef(a, b)[0, 1])

    noise = by_name["white_noise"]
    sine = by_name["sine_offset"]
    pairs = [
        ("noise_vs_sine", noise, sine),
        ("sine_vs_shifted_sine", sine, np.roll(sine, 3)),
        ("noise_vs_affine_noise", noise, -2.5 * noise + 7.0),
        ("noise_vs_constant", noise, by_name["constant"]),
        ("ramp_vs_skewed", by_name["ramp"], by_name["skewed"]),
    ]
    correlations = [{"name": name, "x": [float(v) for v in a], "y": [float(v) for v in b],
                     "r": Corr(a, b)} for name, a, b in pairs]

    doc = {
        "generator": "tools/make_descriptor_fixture.py",
        "seed": SEED,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "windows": windows,
        "correlations": correlations,
    }
    out = pathlib.Path(args.out)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out} ({len(windows)} windows, {len(correlations)} correlations)")


if __name__ == "__main__":
    main()
