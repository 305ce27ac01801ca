"""Heading Kalman filter on a first-order Nomoto model with a gyro bias.

State ``[psi, r, b]``: heading (rad), yaw rate (rad/s), bias of the
rate-of-turn sensor (rad/s). Model (Fossen 2021, Handbook, Sec. 13.3.1, the
"heading autopilot observer"):

    psi' = r,    r' = (K delta - r) / T + w_r,    b' = w_b,

measurements ``heading = psi + v_psi`` and ``rot = r + b + v_r``. The model is
linear, so it is discretised exactly (matrix exponential, with Van Loan's
method for the process noise); the heading residual is wrapped and the
covariance update is in Joseph form. Without a rate-of-turn sensor the bias
is unobservable and stays at its prior. The rudder enters through
``inputs[input_name]`` in :meth:`HeadingEKF.predict`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from observers.base import Observer
from observers.consistency import as_matrix
from observers.kalman import check_dt, gate_of, joseph_update, measurement
from plants.angles import wrap_to_pi
from plants.errors import InputError

__all__ = ["HeadingEKF", "make_heading_ekf"]

Array = NDArray[np.float64]


class HeadingEKF(Observer):
    """Heading, yaw rate and gyro bias from heading (and rate-of-turn) measurements.

    Parameters
    ----------
    K : float
        Nomoto gain, 1/s (0: no rudder model, the rate is a Gauss-Markov process).
    T : float
        Nomoto time constant, s (> 0).
    q_r : float
        Spectral density of the yaw acceleration noise w_r, (rad/s^2)^2 s.
    q_b : float
        Spectral density of the bias drift w_b, (rad/s)^2 / s.
    R_heading : float
        Heading noise variance, rad^2.
    R_rot : float
        Rate-of-turn noise variance, (rad/s)^2.
    P0 : array_like
        Initial covariance: scalar, 3 diagonal values or (3, 3).
    input_name : str
        Name of the rudder input in the ``inputs`` of :meth:`predict`.
    """

    measurements = ("heading", "rot")
    outputs = ("psi", "r", "gyro_bias")

    def __init__(self, K: float = 0.0, T: float = 30.0, q_r: float = 1e-6,
                 q_b: float = 1e-10, R_heading: float = math.radians(0.5) ** 2,
                 R_rot: float = math.radians(0.05) ** 2,
                 P0: ArrayLike = (0.1, 1e-4, 1e-6), input_name: str = "delta") -> None:
        if not math.isfinite(float(K)):
            raise InputError(f"K = {K!r}: expected a finite Nomoto gain (1/s)")
        for n, v in (("T", T), ("R_heading", R_heading), ("R_rot", R_rot)):
            if not math.isfinite(float(v)) or float(v) <= 0:
                raise InputError(f"{n} = {v!r}: expected a finite number > 0")
        for n, v in (("q_r", q_r), ("q_b", q_b)):
            if not math.isfinite(float(v)) or float(v) < 0:
                raise InputError(f"{n} = {v!r}: expected a finite number >= 0")
        self.K, self.T = float(K), float(T)
        self.q_r, self.q_b = float(q_r), float(q_b)
        self.R_heading = np.array([[float(R_heading)]])
        self.R_rot = np.array([[float(R_rot)]])
        self.P0 = as_matrix("P0", P0, 3)
        self.input_name = input_name
        self._A = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / self.T, 0.0], [0.0, 0.0, 0.0]])
        self._B = np.array([0.0, self.K / self.T, 0.0])
        self._Qc = np.diag([0.0, self.q_r, self.q_b])
        self._cache: dict[float, tuple[Array, Array, Array]] = {}
        self._H = {"heading": np.array([[1.0, 0.0, 0.0]]), "rot": np.array([[0.0, 1.0, 1.0]])}
        self.reset({})

    @property
    def measurement_matrices(self) -> dict[str, Array]:
        """The measurement matrices by channel (``heading``, ``rot``: 1 x 3 each), copies."""
        return {k: v.copy() for k, v in self._H.items()}

    def discrete(self, dt: float) -> tuple[Array, Array, Array]:
        """The exact discretisation over ``dt`` s that :meth:`predict` uses, ``Ad``,
        ``Bd``, ``Qd`` (computed once per ``dt``, kept for the next call)."""
        return self._discrete(dt)

    def _discrete(self, dt: float) -> tuple[Array, Array, Array]:
        key = round(dt, 12)
        if key not in self._cache:
            n = 3
            M = np.zeros((2 * n, 2 * n))
            M[:n, :n] = -self._A
            M[:n, n:] = self._Qc
            M[n:, n:] = self._A.T
            E = expm(M * dt)  # Van Loan (1978)
            Ad = E[n:, n:].T
            Qd = Ad @ E[:n, n:]
            Mb = np.zeros((n + 1, n + 1))
            Mb[:n, :n] = self._A
            Mb[:n, n] = self._B
            Bd = expm(Mb * dt)[:n, n]
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = (Ad, Bd, 0.5 * (Qd + Qd.T))
        return self._cache[key]

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start from ``initial`` (keys psi, r, gyro_bias; missing ones 0)."""
        self.x = np.array([float(wrap_to_pi(float(initial.get("psi", 0.0)))),
                           float(initial.get("r", 0.0)), float(initial.get("gyro_bias", 0.0))])
        self.P = self.P0.copy()
        self.nis_log: dict[str, list[float]] = {"heading": [], "rot": []}
        self._last: dict[str, float] = {"nis_heading": math.nan, "nis_rot": math.nan}

    def predict(self, dt: float, inputs: Mapping[str, float] | None = None) -> None:
        """Propagate over ``dt`` s with the rudder ``inputs[input_name]`` (rad) held."""
        dt = check_dt(dt)
        if dt == 0.0:
            return
        delta = float((inputs or {}).get(self.input_name, 0.0))
        Ad, Bd, Qd = self._discrete(dt)
        # x = Ad x + Bd delta and P = (Ad P) Ad^T + Qd in plain arithmetic, each sum
        # from its first term on (numpy's BLAS products round in another order), so
        # that compiled code can repeat exactly these operations
        A = Ad.tolist()
        b = Bd.tolist()
        xs = self.x.tolist()
        P = self.P.tolist()
        x = [(a[0] * xs[0] + a[1] * xs[1]) + a[2] * xs[2] + bi * delta
             for a, bi in zip(A, b, strict=True)]
        x[0] = wrap_to_pi(x[0])
        self.x = np.array(x)
        AP = [[(a[0] * P[0][j] + a[1] * P[1][j]) + a[2] * P[2][j] for j in range(3)]
              for a in A]
        q = Qd.tolist()
        self.P = np.array([[(m[0] * a[0] + m[1] * a[1]) + m[2] * a[2] + q[i][j]
                            for j, a in enumerate(A)] for i, m in enumerate(AP)])

    def update(self, channel: str, z: ArrayLike, t: float = math.nan) -> None:
        """Correct with ``heading`` ([psi], rad) or ``rot`` ([r], rad/s).

        Other workbench channels are ignored; unknown channels raise InputError.
        """
        zz = measurement(self, channel, z, 1)
        if zz is None:
            return
        H = self._H[channel]
        x = self.x
        if channel == "heading":
            res = np.array([wrap_to_pi(float(zz[0]) - float(x[0]))])
        else:  # rot = r + b
            res = zz - H @ x
        R = self.R_heading if channel == "heading" else self.R_rot
        x, self.P, v = joseph_update(x, self.P, res, H, R, gate_of(self))
        x[0] = wrap_to_pi(float(x[0]))
        self.x = x
        self.nis_log[channel].append(v)
        self._last["nis_" + channel] = v

    def estimate(self) -> dict[str, float]:
        """``psi`` (rad), ``r`` (rad/s), ``gyro_bias`` (rad/s)."""
        psi, r, b = self.x.tolist()
        return {"psi": psi, "r": r, "gyro_bias": b}

    def restore(self, x: ArrayLike, P: ArrayLike, nis: Mapping[str, list[float]]) -> None:
        """Set the state a loop that ran this filter elsewhere (the workbench's compiled
        tick) reached, as :meth:`predict` and :meth:`update` would have left it.

        Parameters
        ----------
        x : array_like, shape (3,)
            State (rad, rad/s, rad/s).
        P : array_like, shape (3, 3)
            Covariance.
        nis : mapping
            The NIS of every ``heading`` and ``rot`` update since the reset, in order
            (:attr:`nis_log`).
        """
        self.x = np.array(x, dtype=float)
        self.P = np.array(P, dtype=float)
        self.nis_log = {ch: list(nis[ch]) for ch in ("heading", "rot")}
        self._last = {f"nis_{ch}": v[-1] if v else math.nan for ch, v in self.nis_log.items()}

    def diagnostics(self) -> dict[str, float]:
        """Last NIS per channel and the heading standard deviation (rad)."""
        return {**self._last, "psi_std": math.sqrt(max(self.P[0, 0], 0.0)),
                **gate_of(self).diagnostics()}


def make_heading_ekf(plant: object, section: Mapping[str, object], scenario: object) -> HeadingEKF:
    """Factory of ``heading-ekf`` from ``[observer]``.

    Keys: ``K`` (1/s, default 0: no rudder model), ``T`` (s, default 30),
    ``q_r``, ``q_b``, ``R_heading`` (rad^2, default the scenario's heading noise
    squared), ``R_rot`` ((rad/s)^2, default its rate-of-turn noise squared).
    """
    known = {"K", "T", "q_r", "q_b", "R_heading", "R_rot", "type", "rate_hz"}
    unknown = set(section) - known
    if unknown:
        raise InputError(f"observer (heading-ekf): unknown key(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(sorted(known))}")
    sensors = getattr(scenario, "data", {}).get("sensors", {})
    hn = math.radians(float(sensors.get("heading", {}).get("noise", 0.1)))
    rn = math.radians(float(sensors.get("rot", {}).get("noise", 0.5 / 60.0)))

    def num(key: str, default: float) -> float:
        return float(section.get(key, default))  # type: ignore[arg-type]

    return HeadingEKF(K=num("K", 0.0), T=num("T", 30.0), q_r=num("q_r", 1e-8),
                      q_b=num("q_b", 1e-12), R_heading=num("R_heading", max(hn, 1e-4) ** 2),
                      R_rot=num("R_rot", max(rn, 1e-6) ** 2))
