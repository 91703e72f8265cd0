#!/usr/bin/python3
"""Writes tests/fixtures/wheel_energy.json: numpy/scipy reference values of the wheel-energy
signal blocks (src/core/include/underfoot/core/small_matrix.hpp, core/motor_kalman.hpp,
features/energy_coefficient.hpp, models/wheel_surface_model.hpp, models/surface_membership.hpp).

Run with Debian's interpreter (it has numpy and scipy):
    /usr/bin/python3 tools/make_wheel_energy_fixture.py [--out tests/fixtures/wheel_energy.json]

Contents:
- zoh: scipy.signal.cont2discrete((A, B, C, D), T, method='zoh') of the motor model with the
  published parameters (k_t = C_e, k_p = 1.0, our default) at T = 1/30 s, 0.01 s and 0.1 s, and at
  1/30 s with k_p = 3, k_t = 0.06.
- expm: scipy.linalg.expm of seeded 4x4 and 3x3 matrices scaled to 1-norms that exercise every Pade
  degree (3, 5, 7, 9, 13) and the scaling and squaring, plus the augmented motor matrix.
- kalman: a numpy Kalman filter (predict, update in Joseph form, symmetrised; reset to the
  measurement when the set-point changes: the rule of motor_kalman.hpp) run on a seeded simulated
  motor with three set-point segments; the state and covariance after every step.
- energy: K_e of a deterministic 3-motor sequence (zero and negative speeds included), over all
  samples and over the last 20.
- harmonic / polynomial / dct: numpy.linalg.lstsq of the harmonic model (published basis and
  another), numpy.polyfit / polyval of degree 4 and 6, scipy.fft.dct(type=2) of the 72 bin means and
  the kept coefficients; MAPE and the per-direction residual spreads of each.
- membership: scipy.stats.norm.pdf memberships + 1e-3, normalised, EMA memory, argmax.
Floats are written by json (repr), so they parse back to the same doubles.
"""
import argparse
import json
import pathlib

import numpy as np
import scipy
import scipy.fft
import scipy.linalg
import scipy.signal
import scipy.stats

SEED = 20250305

J, B_FRICTION, L, R, CE = 7.1e-6, 1e-3, 8.9e-3, 5.3351, 0.0501


def MotorModel(kp=1.0, kt=None):
    kt = CE if kt is None else kt
    a = np.array([[-R / L, -(kp + CE) / L, 0.0], [kt / J, -B_FRICTION / J, -1.0 / J], [0.0, 0.0, 0.0]])
    b = np.array([[kp / L], [0.0], [0.0]])
    c = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return a, b, c, kt


def Zoh(kp, kt, period):
    a, b, c, _ = MotorModel(kp, kt)
    ad, bd, _, _, _ = scipy.signal.cont2discrete((a, b, c, np.zeros((2, 1))), period, method="zoh")
    return ad, bd


def ExpmCases(rng):
    cases = []
    for n, norm in ((4, 0.01), (4, 0.2), (4, 0.9), (4, 2.0), (4, 5.0), (4, 40.0), (3, 300.0)):
        m = rng.normal(size=(n, n))
        m *= norm / np.abs(m).sum(axis=0).max()
        cases.append(m)
    a, b, _, _ = MotorModel()
    aug = np.zeros((4, 4))
    aug[:3, :3] = a / 30.0
    aug[:3, 3:] = b / 30.0
    cases.append(aug)
    return [{"a": m.tolist(), "expm": scipy.linalg.expm(m).tolist(), "norm1": float(np.abs(m).sum(axis=0).max())}
            for m in cases]


def Kalman(rng):
    period = 1.0 / 30.0
    ad, bd = Zoh(1.0, None, period)
    q = np.diag([1e-5, 1e-2, 1e-8])
    rr = np.diag([1e-4, 0.25])
    g = np.array([[1.0, 0.0], [0.0, 1.0], [CE, -B_FRICTION]])
    p0 = g @ rr @ g.T + q  # the default initial covariance
    c = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    setpoints = [20.0] * 40 + [35.0] * 40 + [-15.0] * 40
    loads = [2e-3] * 40 + [4e-3] * 40 + [-3e-3] * 40
    truth = np.array([0.0, 0.0, 0.0])
    x = None
    p = None
    last_sp = None
    steps = []
    for sp, load in zip(setpoints, loads):
        truth = ad @ truth + (bd * sp).ravel()
        truth[2] = load  # the surface's load torque (a step between segments)
        z = truth[:2] + rng.normal(size=2) * np.sqrt([1e-4, 0.25])
        if x is None or sp != last_sp:
            x = np.array([z[0], z[1], CE * z[0] - B_FRICTION * z[1]])
            p = p0.copy()
            last_sp = sp
            reset = True
        else:
            x = ad @ x + (bd * sp).ravel()
            p = ad @ p @ ad.T + q
            s = c @ p @ c.T + rr
            k = p @ c.T @ np.linalg.inv(s)
            x = x + k @ (z - c @ x)
            ikc = np.eye(3) - k @ c
            p = ikc @ p @ ikc.T + k @ rr @ k.T
            p = 0.5 * (p + p.T)
            reset = False
        steps.append({"setpoint": sp, "current": float(z[0]), "speed": float(z[1]), "reset": reset,
                      "x": x.tolist(), "p": p.ravel().tolist()})
    return {"sample_period": period, "process_noise": q.ravel().tolist(),
            "measurement_noise": rr.ravel().tolist(), "initial_covariance": p0.ravel().tolist(), "steps": steps}


def Energy():
    n, m = 50, 3
    k = np.arange(n)[:, None]
    i = np.arange(m)[None, :]
    currents = 0.15 + 0.1 * np.sin(0.3 * k + i) + 0.02 * np.cos(1.7 * k * (i + 1))
    speeds = 25.0 * np.cos(0.11 * k + 2.0 * i)
    speeds[7, 1] = 0.0
    speeds[19, :] = 0.0
    currents[30, 2] = -0.05
    u = np.abs(currents) * R * np.sign(speeds) + CE * speeds  # the method's U, current as a magnitude

    def Ke(rows):
        return float(np.sum(np.abs(u[rows]) * np.abs(currents[rows])) / (np.sum(np.abs(u[rows])) * 0.17))

    return {"num_motors": m, "currents": currents.ravel().tolist(), "speeds": speeds.ravel().tolist(),
            "ke_all": Ke(slice(0, n)), "window": 20, "ke_last_window": Ke(slice(n - 20, n)),
            "ke_prefix": [Ke(slice(0, j + 1)) for j in range(n)],
            "ke_window_prefix": [Ke(slice(max(0, j + 1 - 20), j + 1)) for j in range(n)]}


def HarmonicRegressors(alpha, basis):
    n1, p1, n2, p2 = basis
    d = np.pi / 180.0
    return np.column_stack([np.ones_like(alpha), np.cos(d * (n1 * alpha + p1)), np.cos(d * (n2 * alpha + p2))])


def Bins(alpha):
    return np.floor(alpha / 5.0 + 0.5).astype(int) % 72


def Spreads(alpha, ke, fitted):
    r = ke - fitted
    b = Bins(alpha)
    about_model, about_mean = [], []
    for j in range(72):
        rj = r[b == j]
        if len(rj):
            about_model.append(np.sqrt(np.mean(rj ** 2)))
            about_mean.append(np.std(rj))
    return float(np.mean(about_model)), float(np.mean(about_mean))


def Mape(ke, fitted):
    return float(100.0 * np.mean(np.abs((ke - fitted) / ke)))


def SurfaceSamples(rng):
    # Every 5-degree direction 3 times with jitter inside the bin, K_e of a surface with harmonics of
    # orders 2 and 6 plus a weak order 1, and noise.
    base = np.repeat(np.arange(72) * 5.0, 3)
    alpha = np.mod(base + rng.uniform(-2.4, 2.4, size=base.size), 360.0)
    d = np.pi / 180.0
    ke = (1.3 + 0.12 * np.cos(d * (2 * alpha + 5)) + 0.05 * np.cos(d * (6 * alpha + 15))
          + 0.01 * np.cos(d * alpha) + 0.01 * rng.normal(size=alpha.size))
    return alpha, ke


def Harmonic(alpha, ke):
    out = []
    for basis in ((2.0, 5.0, 6.0, 15.0), (1.0, 0.0, 3.0, 30.0)):
        x = HarmonicRegressors(alpha, basis)
        coef, *_ = np.linalg.lstsq(x, ke, rcond=None)
        fitted = x @ coef
        sm, sd = Spreads(alpha, ke, fitted)
        out.append({"basis": list(basis), "amplitude": coef.tolist(), "mape": Mape(ke, fitted),
                    "std_about_model": sm, "std_about_mean": sd})
    # Few directions: the identification case (4 directions, 5 samples each).
    dirs = np.array([10.0, 50.0, 130.0, 200.0])
    a4 = np.repeat(dirs, 5)
    k4 = 1.1 + 0.2 * np.cos(np.pi / 180 * (2 * a4 + 5)) + 0.03 * np.cos(np.pi / 180 * (6 * a4 + 15)) \
        + 0.005 * np.sin(np.arange(a4.size))
    x = HarmonicRegressors(a4, (2.0, 5.0, 6.0, 15.0))
    coef, *_ = np.linalg.lstsq(x, k4, rcond=None)
    few = {"alpha": a4.tolist(), "ke": k4.tolist(), "amplitude": coef.tolist(), "mape": Mape(k4, x @ coef)}
    return out, few


def Polynomial(alpha, ke):
    out = []
    for degree in (4, 6):
        p = np.polyfit(alpha, ke, degree)
        fitted = np.polyval(p, alpha)
        sm, sd = Spreads(alpha, ke, fitted)
        out.append({"degree": degree, "polyfit": p.tolist(), "fitted": fitted.tolist(), "mape": Mape(ke, fitted),
                    "std_about_model": sm, "std_about_mean": sd})
    return out


def Dct(alpha, ke):
    b = Bins(alpha)
    means = np.array([ke[b == j].mean() for j in range(72)])
    y = scipy.fft.dct(means, type=2)
    order = sorted(range(1, 72), key=lambda k: (-abs(y[k]), k))
    k1, k2 = order[0], order[1]
    assert abs(abs(y[k2]) - abs(y[order[2]])) > 1e-6 * abs(y[0]), "near tie in the kept DCT coefficients"
    n = 72.0
    amp = [y[0] / (2 * n), y[k1] / n, y[k2] / n]
    basis = (k1 / 2.0, 1.25 * k1, k2 / 2.0, 1.25 * k2)
    fitted = HarmonicRegressors(alpha, basis) @ np.array(amp)
    # The inverse DCT of the kept coefficients equals the model at the bin centres.
    kept = np.zeros(72)
    kept[[0, k1, k2]] = y[[0, k1, k2]]
    recon = scipy.fft.idct(kept, type=2)
    centres = HarmonicRegressors(np.arange(72) * 5.0, basis) @ np.array(amp)
    assert np.max(np.abs(recon - centres)) < 1e-12
    sm, sd = Spreads(alpha, ke, fitted)
    return {"bin_mean": means.tolist(), "dct": y.tolist(), "kept": [k1, k2], "amplitude": amp,
            "basis": list(basis), "mape": Mape(ke, fitted), "std_about_model": sm, "std_about_mean": sd}


def Membership(rng):
    models = [[1.0, 0.1, 0.02], [1.3, 0.12, 0.05], [1.8, -0.05, 0.03]]
    sigmas = [0.05, 0.08, 0.1]
    a = 0.3
    basis = (2.0, 5.0, 6.0, 15.0)
    steps = []
    mem = None
    for t in range(40):
        alpha = float((t * 17.0) % 360.0)
        surface = 0 if t < 15 else (1 if t < 30 else 2)
        f = HarmonicRegressors(np.array([alpha]), basis) @ np.array(models[surface])
        ke = float(f[0] + sigmas[surface] * rng.normal())
        if t == 33:
            ke = 9.0  # far from every model: every pdf underflows, p is the uniform floor
        p = np.array([scipy.stats.norm.pdf(ke - (HarmonicRegressors(np.array([alpha]), basis) @ np.array(m))[0],
                                           0.0, s) for m, s in zip(models, sigmas)]) + 1e-3
        p /= p.sum()
        mem = p.copy() if mem is None else (1 - a) * mem + a * p
        mem /= mem.sum()
        steps.append({"alpha": alpha, "ke": ke, "p": p.tolist(), "memory": mem.tolist(),
                      "label": int(np.argmax(mem))})
    return {"models": models, "sigmas": sigmas, "memory_coefficient": a, "steps": steps}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parent.parent
                                         / "tests" / "fixtures" / "wheel_energy.json"))
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    zoh = []
    for kp, kt, period in ((1.0, None, 1.0 / 30.0), (1.0, None, 0.01), (1.0, None, 0.1), (3.0, 0.06, 1.0 / 30.0)):
        ad, bd = Zoh(kp, kt, period)
        zoh.append({"controller_gain": kp, "torque_constant": kt, "sample_period": period,
                    "ad": ad.tolist(), "bd": bd.ravel().tolist()})
    alpha, ke = SurfaceSamples(rng)
    harmonic, few = Harmonic(alpha, ke)
    out = {
        "generator": "tools/make_wheel_energy_fixture.py",
        "numpy": np.__version__, "scipy": scipy.__version__, "seed": SEED,
        "zoh": zoh,
        "expm": ExpmCases(rng),
        "kalman": Kalman(rng),
        "energy": Energy(),
        "surface_samples": {"alpha": alpha.tolist(), "ke": ke.tolist()},
        "harmonic": harmonic,
        "harmonic_few_directions": few,
        "polynomial": Polynomial(alpha, ke),
        "dct": Dct(alpha, ke),
        "membership": Membership(rng),
    }
    pathlib.Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
