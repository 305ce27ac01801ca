"""The compiled Kalman building blocks of ``observers.kalman`` against plain numpy algebra."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from observers.gnss_ekf import GNSSEKF
from observers.kalman import _joseph_numpy, check_dt, joseph_update
from plants.errors import InputError


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return A @ A.T + 0.1 * np.eye(n)


@pytest.mark.parametrize("n,m", [(3, 1), (5, 2), (6, 1), (6, 2)])
def test_closed_form_joseph_update_equals_the_linalg_solve_form(n: int, m: int) -> None:
    """Closed-form S^-1 (1x1, 2x2) gives the Joseph update of numpy.linalg.solve to 1e-12
    (same algebra: Bucy & Joseph 1968; NIS nu^T S^-1 nu, Bar-Shalom et al. 2001, 5.4)."""
    rng = np.random.default_rng(n * 10 + m)
    for _ in range(20):
        x = rng.standard_normal(n)
        P = _spd(rng, n)
        H = rng.standard_normal((m, n))
        R = _spd(rng, m)
        nu = rng.standard_normal(m)
        xa, Pa, va = joseph_update(x, P, nu, H, R)
        xb, Pb, vb = _joseph_numpy(x, P, nu, H, R)
        scale = np.abs(Pb).max()
        assert np.allclose(xa, xb, rtol=1e-12, atol=1e-12 * np.abs(xb).max())
        assert np.allclose(Pa, Pb, rtol=1e-10, atol=1e-12 * scale)
        assert va == pytest.approx(vb, rel=1e-10)
        assert np.array_equal(Pa, Pa.T)  # symmetrised exactly


def test_singular_innovation_covariance_raises() -> None:
    """S = H P H^T + R = 0 (no prior uncertainty, no noise) has no inverse: LinAlgError,
    as numpy.linalg.solve raised before."""
    P = np.diag([0.0, 1.0, 1.0])
    H = np.array([[1.0, 0.0, 0.0]])
    with pytest.raises(np.linalg.LinAlgError, match="Singular"):
        joseph_update(np.zeros(3), P, np.array([1.0]), H, np.zeros((1, 1)))


def test_threads_use_their_own_buffers() -> None:
    """Updates in 4 threads at once give exactly the serial results (buffers per thread)."""
    rng = np.random.default_rng(7)
    cases = [(rng.standard_normal(5), _spd(rng, 5), rng.standard_normal(2),
              rng.standard_normal((2, 5)), _spd(rng, 2)) for _ in range(4)]
    serial = [joseph_update(*c) for c in cases]
    out: dict[int, list] = {}

    def work(i: int) -> None:
        out[i] = [joseph_update(*cases[i]) for _ in range(300)]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(4):
        for xa, Pa, va in out[i]:
            assert np.array_equal(xa, serial[i][0]) and np.array_equal(Pa, serial[i][1])
            assert va == serial[i][2]


def test_gnss_ekf_predict_is_the_euler_step_of_fossen_2022() -> None:
    """One compiled predict step equals the Euler model and A P A^T + E_d Q_d E_d^T written
    out in numpy (Fossen 2022, J. Mar. Sci. Technol. 27:806-813, Sec. 2)."""
    f = GNSSEKF(Q=(0.3, 0.02), alpha1=0.01, alpha2=0.02, h=0.1)
    rng = np.random.default_rng(5)
    x = np.array([10.0, -4.0, 6.0, 3.14, 0.05])  # chi + h w > pi: wraps
    P = _spd(rng, 5)
    f.x, f.P = x.copy(), P.copy()
    h = 0.1
    f.predict(h)
    U, chi, w = x[2], x[3], x[4]
    c, s = math.cos(chi), math.sin(chi)
    A = np.eye(5)
    A[0, 2], A[0, 3], A[1, 2], A[1, 3] = h * c, -h * U * s, h * s, h * U * c
    A[2, 2], A[3, 4], A[4, 4] = 1 - h * 0.01, h, 1 - h * 0.02
    Ed = np.zeros((5, 2))
    Ed[2, 0] = Ed[4, 1] = h
    x_ref = np.array([x[0] + h * U * c, x[1] + h * U * s, U - h * 0.01 * U,
                      (chi + h * w + math.pi) % (2 * math.pi) - math.pi, w - h * 0.02 * w])
    P_ref = A @ P @ A.T + Ed @ np.diag([0.3, 0.02]) @ Ed.T
    assert np.allclose(f.x, x_ref, rtol=1e-14, atol=1e-14)
    assert f.x[3] < 0.0  # 3.145 rad wrapped to -3.138 rad
    assert np.allclose(f.P, P_ref, rtol=1e-13, atol=1e-13 * np.abs(P_ref).max())


def test_check_dt_rejects_negative_and_nan() -> None:
    """dt must be finite and >= 0 s; the message names dt and the value."""
    assert check_dt(0.25) == 0.25
    with pytest.raises(InputError, match=r"dt = -1.0: expected a finite number >= 0 s"):
        check_dt(-1.0)
    with pytest.raises(InputError, match=r"dt = nan"):
        check_dt(math.nan)
