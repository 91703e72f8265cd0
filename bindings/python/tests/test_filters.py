"""underfoot.filters against the recurrences written out in numpy (models/temporal_smoothing.hpp,
core/motor_kalman.hpp), on seeded random probabilities and a simulated motor."""

import numpy as np
import pytest
import scipy.signal

from underfoot import filters as F


def probabilities(rows, classes, seed):
    """Classifier-like posteriors: a true class that changes in runs, confident but noisy rows."""
    rng = np.random.default_rng(seed)
    truth = np.repeat(rng.integers(0, classes, rows // 10 + 1), 10)[:rows]
    alpha = np.ones((rows, classes))
    alpha[np.arange(rows), truth] = 6.0
    return np.array([rng.dirichlet(a) for a in alpha])


# ---------------------------------------------------------------------------------------------
# EMA


def ref_ema(P, alpha):
    out = np.empty_like(P)
    s = P[0].copy()
    out[0] = s
    for t in range(1, len(P)):
        s = (1 - alpha) * s + alpha * P[t]
        out[t] = s
    return out


def test_ema_matches_recurrence():
    P = probabilities(300, 5, seed=1)
    f = F.EmaSmoother(5, 0.2)
    assert f.num_classes == 5 and f.alpha == 0.2
    got = f.update_many(P)
    np.testing.assert_allclose(got, ref_ema(P, 0.2), rtol=1e-14, atol=1e-16)
    assert np.abs(got - P).max() > 0.1  # it does smooth


def test_ema_update_equals_update_many_and_reset_restarts():
    P = probabilities(120, 4, seed=2)
    batch = F.EmaSmoother(4, 0.35).update_many(P)
    f = F.EmaSmoother(4, 0.35)
    one = np.array([f.update(p) for p in P[:60]])
    np.testing.assert_array_equal(one, batch[:60])
    np.testing.assert_array_equal(f.update_many(P[60:]), batch[60:])
    f.reset()
    np.testing.assert_array_equal(f.update(P[7]), P[7])
    alpha_one = F.EmaSmoother(4, 1.0).update_many(P)
    np.testing.assert_array_equal(alpha_one, P)


# ---------------------------------------------------------------------------------------------
# HMM forward filter


def ref_hmm(P, priors, q, eps=1e-3):
    c = P.shape[1]
    b = np.asarray(priors, float) / np.sum(priors)
    A = np.full((c, c), q / (c - 1))
    np.fill_diagonal(A, 1 - q)
    out = np.empty_like(P)
    for t, p in enumerate(P):
        b = (b @ A) * (p + eps)
        b = b / b.sum()
        out[t] = b
    return out


def test_hmm_matches_forward_algorithm():
    P = probabilities(400, 6, seed=3)
    priors = np.array([3.0, 1.0, 1.0, 2.0, 0.5, 0.5])
    f = F.HmmForwardFilter(priors, 0.05)
    assert f.num_classes == 6 and f.switch_probability == 0.05
    np.testing.assert_allclose(f.priors, priors / priors.sum(), rtol=1e-15)
    assert F.HmmForwardFilter.emission_floor == 1e-3
    got = f.update_many(P)
    np.testing.assert_allclose(got, ref_hmm(P, priors, 0.05), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got.sum(axis=1), 1.0, rtol=1e-14)
    # It filters: fewer label changes than the raw argmax.
    assert np.count_nonzero(np.diff(got.argmax(1))) < np.count_nonzero(np.diff(P.argmax(1)))


def test_hmm_update_equals_update_many_and_reset_goes_back_to_the_priors():
    P = probabilities(100, 3, seed=4)
    batch = F.HmmForwardFilter([1, 1, 2], 0.1).update_many(P)
    f = F.HmmForwardFilter([1, 1, 2], 0.1)
    np.testing.assert_array_equal(np.array([f.update(p) for p in P]), batch)
    f.reset()
    np.testing.assert_array_equal(f.update(P[0]), batch[0])


# ---------------------------------------------------------------------------------------------
# Memory function


def ref_memory(P, form, a, b):
    f1 = {"linear": lambda s: a * s, "polynomial": lambda s: s**a, "exponential": lambda s: np.exp(a * s)}[form]
    f2 = {"linear": lambda p: b * p, "polynomial": lambda p: p**b, "exponential": lambda p: np.exp(b * p)}[form]
    out = np.empty_like(P)
    s = P[0] / P[0].sum()
    out[0] = s
    for t in range(1, len(P)):
        s = f1(s) + f2(P[t])
        s = s / s.sum()
        out[t] = s
    return out


@pytest.mark.parametrize("form,a,b", [("linear", 1.0, 1.0), ("polynomial", 2.0, 3.0), ("exponential", 3.0, 8.0), ("exponential", 1.5, 4.5)])
def test_memory_function_matches_reference(form, a, b):
    P = probabilities(200, 4, seed=5)
    config = F.MemoryFunctionConfig(form, a, b)
    assert config.form == getattr(F.MemoryForm, form) and config.a == a and config.b == b
    f = F.MemoryFunction(4, config)
    got = f.update_many(P)
    np.testing.assert_allclose(got, ref_memory(P, form, a, b), rtol=1e-12, atol=1e-300)
    g = F.MemoryFunction(4, config)
    np.testing.assert_array_equal(np.array([g.update(p) for p in P]), got)
    g.reset()
    np.testing.assert_allclose(g.update(P[3]), P[3] / P[3].sum(), rtol=1e-15)


def test_memory_function_config_defaults_and_enum():
    c = F.MemoryFunctionConfig()
    assert c.form == F.MemoryForm.exponential and (c.a, c.b) == (3.0, 8.0)
    assert "exponential" in repr(c)
    c.form = F.MemoryForm.linear
    c.a = 2.0
    assert F.MemoryFunction(3, c).config.a == 2.0
    assert F.MemoryFunction(3).config.form == F.MemoryForm.exponential


# ---------------------------------------------------------------------------------------------
# Filter errors


def test_smoother_errors():
    with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\]"):
        F.EmaSmoother(3, 0.0)
    with pytest.raises(ValueError, match=r"num_classes must be in 1..kMaxClasses \(kMaxClasses = 64"):
        F.EmaSmoother(65, 0.5)
    with pytest.raises(ValueError, match=r"priors: every class prior must be > 0"):
        F.HmmForwardFilter([0.5, 0.0, 0.5], 0.1)
    with pytest.raises(ValueError, match=r"priors: the number of classes must be in 2..kMaxClasses"):
        F.HmmForwardFilter([1.0], 0.1)
    with pytest.raises(ValueError, match=r"switch_probability must be in \[0, 1\)"):
        F.HmmForwardFilter([1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match=r"priors, class 1: not finite"):
        F.HmmForwardFilter([1.0, np.nan], 0.1)
    with pytest.raises(ValueError, match=r"memory function constants a and b must be in \(0, 50\)"):
        F.MemoryFunction(3, F.MemoryFunctionConfig("exponential", 60.0, 8.0))
    with pytest.raises(ValueError, match=r"form: expected 'linear', 'polynomial' or 'exponential', got 'cubic'"):
        F.MemoryFunctionConfig("cubic")
    f = F.EmaSmoother(5, 0.5)
    with pytest.raises(ValueError, match=r"p: expected 5 class probabilities, got 4"):
        f.update(np.full(4, 0.25))
    with pytest.raises(ValueError, match=r"p, class 2: not finite \(nan\)"):
        f.update(np.array([0.2, 0.2, np.nan, 0.2, 0.2]))
    with pytest.raises(ValueError, match=r"P: expected 5 columns \(one per class\), got 3"):
        f.update_many(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"P, row 1, class 0: not finite"):
        f.update_many(np.array([[0.2] * 5, [np.inf] + [0.2] * 4]))
    with pytest.raises(ValueError, match=r"p: expected a 1-D array, got 2-D"):
        f.update(np.zeros((1, 5)))
    h = F.HmmForwardFilter([1, 1], 0.1)
    with pytest.raises(ValueError, match=r"p, class 0: a probability must be in \[0, 1\], got 1.5"):
        h.update(np.array([1.5, 0.0]))
    with pytest.raises(ValueError, match=r"P, row 0, class 1: a probability must be in \[0, 1\], got -0.1"):
        F.MemoryFunction(2).update_many(np.array([[0.5, -0.1]]))


# ---------------------------------------------------------------------------------------------
# Motor Kalman filter

J, B_FRICTION, L, R, CE, KP, T = 7.1e-6, 1e-3, 8.9e-3, 5.3351, 0.0501, 1.0, 1.0 / 30.0
Q = np.diag([1e-5, 1e-2, 1e-8])
RN = np.diag([1e-4, 0.25])


def continuous_model(kt=CE):
    A = np.array([[-R / L, -(KP + CE) / L, 0.0], [kt / J, -B_FRICTION / J, -1.0 / J], [0.0, 0.0, 0.0]])
    Bm = np.array([[KP / L], [0.0], [0.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return A, Bm, C


def motor_run(n, seed, ad, bd):
    """Set-points that change every 60 samples, a load torque that drifts, noisy measurements."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(5.0, 40.0, n // 60 + 1), 60)[:n]
    x = np.zeros(3)
    x[2] = 2e-3
    current, speed = np.empty(n), np.empty(n)
    for k in range(n):
        x = ad @ x + bd * u[k]
        x[2] += rng.normal(0, 1e-4)
        current[k] = x[0] + rng.normal(0, 0.01)
        speed[k] = x[1] + rng.normal(0, 0.5)
    return current, speed, u


def ref_kalman(current, speed, u, ad, bd, p0, kt=CE, threshold=0.0):
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    out = np.empty((len(current), 3))
    x = P = None
    sp = None
    for k in range(len(current)):
        y = np.array([current[k], speed[k]])
        if x is None or abs(u[k] - sp) > threshold:
            x = np.array([current[k], speed[k], kt * current[k] - B_FRICTION * speed[k]])
            P = p0.copy()
            sp = u[k]
        else:
            x = ad @ x + bd * u[k]
            P = ad @ P @ ad.T + Q
            S = C @ P @ C.T + RN
            K = P @ C.T @ np.linalg.inv(S)
            x = x + K @ (y - C @ x)
            IKC = np.eye(3) - K @ C
            P = IKC @ P @ IKC.T + K @ RN @ K.T
            P = 0.5 * (P + P.T)
        out[k] = x
    return out


def test_kalman_discretisation_matches_scipy_zoh():
    f = F.MotorKalmanFilter()
    A, Bm, C = continuous_model()
    ad, bd, *_ = scipy.signal.cont2discrete((A, Bm, C, np.zeros((2, 1))), T, method="zoh")
    np.testing.assert_allclose(f.ad, ad, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f.bd, bd[:, 0], rtol=1e-9, atol=1e-12)
    G = np.array([[1.0, 0.0], [0.0, 1.0], [CE, -B_FRICTION]])
    np.testing.assert_allclose(f.initial_covariance, G @ RN @ G.T + Q, rtol=1e-14)
    assert f.torque_constant == CE
    g = F.MotorKalmanFilter(sample_period=0.01, torque_constant=0.06)
    A2, Bm2, _ = continuous_model(kt=0.06)
    ad2, bd2, *_ = scipy.signal.cont2discrete((A2, Bm2, C, np.zeros((2, 1))), 0.01, method="zoh")
    np.testing.assert_allclose(g.ad, ad2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(g.bd, bd2[:, 0], rtol=1e-9, atol=1e-12)


def test_kalman_filter_matches_the_recurrence_with_resets():
    f = F.MotorKalmanFilter()
    current, speed, u = motor_run(600, seed=7, ad=f.ad, bd=f.bd)
    got = f.step_many(current, speed, u)
    assert got.shape == (600, 3)
    want = ref_kalman(current, speed, u, f.ad, f.bd, f.initial_covariance)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    # Filtering helps: the speed estimate is closer to the noise-free trend than the measurement.
    assert np.std(np.diff(got[:, 1])) < np.std(np.diff(speed))
    # A reset at every set-point change: the estimate equals the measurement there.
    changes = np.flatnonzero(np.diff(u)) + 1
    np.testing.assert_array_equal(got[changes, 0], current[changes])
    np.testing.assert_array_equal(got[changes, 1], speed[changes])


def test_kalman_step_equals_step_many_and_state_and_reset():
    f = F.MotorKalmanFilter(setpoint_change_threshold=100.0, initial_covariance=np.eye(3) * 1e-3)
    current, speed, u = motor_run(200, seed=8, ad=f.ad, bd=f.bd)
    batch = f.step_many(current, speed, u)
    np.testing.assert_allclose(batch, ref_kalman(current, speed, u, f.ad, f.bd, np.eye(3) * 1e-3, threshold=100.0), rtol=1e-9, atol=1e-12)
    f.reset()
    assert not f.started
    one = np.array([f.step(i, w, s) for i, w, s in zip(current, speed, u)])
    np.testing.assert_array_equal(one, batch)
    assert f.started
    np.testing.assert_array_equal(f.state, batch[-1])
    P = f.covariance
    np.testing.assert_array_equal(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_kalman_errors():
    with pytest.raises(ValueError, match=r"MotorKalmanConfig.motor.inertia must be > 0"):
        F.MotorKalmanFilter(inertia=-1.0)
    with pytest.raises(ValueError, match=r"MotorKalmanConfig.sample_period must be > 0"):
        F.MotorKalmanFilter(sample_period=float("nan"))
    with pytest.raises(ValueError, match=r"MotorKalmanConfig.process_noise must be a finite symmetric positive semi-definite"):
        F.MotorKalmanFilter(process_noise=np.array([[1e-5, 1e-3, 0], [0, 1e-2, 0], [0, 0, 1e-8]]))
    with pytest.raises(ValueError, match=r"MotorKalmanConfig.measurement_noise must be a finite symmetric positive definite"):
        F.MotorKalmanFilter(measurement_noise=np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"process_noise: expected a 3x3 matrix"):
        F.MotorKalmanFilter(process_noise=np.eye(2))
    f = F.MotorKalmanFilter()
    with pytest.raises(ValueError, match=r"current must be finite, got nan"):
        f.step(np.nan, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"speed has 9 samples, current has 10"):
        f.step_many(np.zeros(10), np.zeros(9), np.zeros(10))
    with pytest.raises(ValueError, match=r"setpoint, sample 4: not finite"):
        u = np.zeros(10)
        u[4] = np.inf
        f.step_many(np.zeros(10), np.zeros(10), u)
