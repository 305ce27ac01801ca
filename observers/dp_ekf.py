"""Extended Kalman filter with wave states for 3-DOF dynamic positioning.

The process model is that of the passive observer (:mod:`observers.passive_dp`;
Fossen 2021 Ch. 13, after Balchen, Jenssen and Saelid's DP Kalman filter of 1976)
driven by white noise, with the gains computed by the Kalman filter instead of
fixed::

    xi1' = xi2,  xi2' = -Omega^2 xi1 - 2 Lambda Omega xi2 + K_w w_w   (WF, per DOF)
    eta' = R(psi) nu
    M nu' = -D nu + R(psi)^T b + tau + w_nu
    b'   = -T_b^-1 b + w_b
    y    = eta + xi2 + v   (GNSS x, y moved to the origin; compass psi)

K_w per DOF = sigma_wave sqrt(4 lambda omega0) (the WF motion's stationary standard
deviation is sigma_wave). Discretised by explicit Euler at the observer period with
the Jacobian of the rotation terms (the EKF linearises about the estimated heading);
each measurement channel is applied when it arrives (Joseph-form update).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from observers.base import Observer
from plants.angles import wrap_to_pi
from plants.errors import InputError

__all__ = ["DPWaveEKF", "make_dp_ekf"]

Array = NDArray[np.float64]


class DPWaveEKF(Observer):
    """15-state EKF (WF 6, pose 3, velocity 3, bias 3); estimate = LF pose and velocity.

    Parameters
    ----------
    M, D : ndarray, shape (3, 3)
        Mass and linear damping matrices of the DP model.
    tau_of : callable
        ``inputs -> tau (3,)`` actuator force, N, N m.
    omega0 : sequence of 3 float
        Wave peak frequencies per DOF, rad/s.
    sigma_wave : sequence of 3 float
        Expected WF motion std per DOF (m, m, rad).
    sigma_gnss, sigma_psi : float
        Measurement noise std, m and rad.
    q_nu : sequence of 3 float
        Velocity process noise spectral densities, (m/s^2)^2 s and (rad/s^2)^2 s.
    q_b : sequence of 3 float
        Bias drift spectral densities, N^2/s and (N m)^2/s.
    lam, T_b : float
        Wave damping; bias time constant, s.
    lever_arm : tuple of float
        GNSS antenna in body axes, m.
    """

    measurements = ("gnss", "heading", "wind")
    outputs = ("x", "y", "psi", "u", "v", "r")

    def __init__(self, M: Array, D: Array, tau_of: Callable[[Mapping[str, float]], Array],
                 omega0: Sequence[float], sigma_wave: Sequence[float], sigma_gnss: float,
                 sigma_psi: float, q_nu: Sequence[float], q_b: Sequence[float],
                 lam: float = 0.1, T_b: float = 1000.0,
                 lever_arm: tuple[float, float] = (0.0, 0.0)) -> None:
        w0 = np.asarray(omega0, dtype=float)
        sw = np.asarray(sigma_wave, dtype=float)
        qn = np.asarray(q_nu, dtype=float)
        qb = np.asarray(q_b, dtype=float)
        for name, v in (("omega0", w0), ("sigma_wave", sw), ("q_nu", qn), ("q_b", qb)):
            if v.shape != (3,) or np.any(~(v > 0)) or not np.all(np.isfinite(v)):
                raise InputError(f"dp-ekf: {name} = {v.tolist()!r}: expected 3 finite "
                                 "numbers > 0")
        for name, s in (("sigma_gnss", sigma_gnss), ("sigma_psi", sigma_psi), ("lam", lam),
                        ("T_b", T_b)):
            if not (math.isfinite(s) and s > 0):
                raise InputError(f"dp-ekf: {name} = {s!r}: expected a finite number > 0")
        self.M = np.asarray(M, dtype=float)
        self.Minv = np.linalg.inv(self.M)
        self.MinvD = self.Minv @ np.asarray(D, dtype=float)
        self.tau_of = tau_of
        self.w0, self.lam, self.Tb = w0, float(lam), float(T_b)
        self.Kw = sw * np.sqrt(4.0 * lam * w0)
        self.qn, self.qb = qn, qb
        self.Rg, self.Rpsi = float(sigma_gnss) ** 2, float(sigma_psi) ** 2
        self.lx, self.ly = (float(v) for v in lever_arm)
        self._P0 = np.diag(np.concatenate([(2 * sw / w0) ** 2, (2 * sw) ** 2, [4.0, 4.0, 1e-3],
                                           [0.01, 0.01, 1e-6], [1e10, 1e10, 1e14]]))
        self.reset({})

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start at the initial pose and velocity (by name), no waves, no bias."""
        self.z = np.zeros(15)
        self.z[6:9] = [float(initial.get(k, 0.0)) for k in ("x", "y", "psi")]
        self.z[9:12] = [float(initial.get(k, 0.0)) for k in ("u", "v", "r")]
        self.P = self._P0.copy()
        self._psi_meas = float(self.z[8])
        self._wind: tuple[float, float] | None = None
        self._nis = math.nan

    def predict(self, dt: float, inputs: Mapping[str, float]) -> None:
        """Euler step of the process model and the covariance over ``dt`` s."""
        z = self.z
        tau = np.asarray(self.tau_of(inputs), dtype=float)
        psi = z[8]
        c, s = math.cos(psi), math.sin(psi)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        dR = np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 0.0]])
        xi1, xi2, nu, b = z[0:3], z[3:6], z[9:12], z[12:15]
        A = np.zeros((15, 15))
        A[0:3, 3:6] = np.eye(3)
        A[3:6, 0:3] = -np.diag(self.w0**2)
        A[3:6, 3:6] = -np.diag(2.0 * self.lam * self.w0)
        A[6:9, 9:12] = R
        A[6:9, 8] += dR @ nu
        A[9:12, 9:12] = -self.MinvD
        A[9:12, 12:15] = self.Minv @ R.T
        A[9:12, 8] += self.Minv @ (dR.T @ b)
        A[12:15, 12:15] = -np.eye(3) / self.Tb
        dz = np.concatenate([xi2, -self.w0**2 * xi1 - 2.0 * self.lam * self.w0 * xi2, R @ nu,
                             self.Minv @ (-self.M @ self.MinvD @ nu + R.T @ b + tau),
                             -b / self.Tb])
        self.z = z + dt * dz
        F = np.eye(15) + dt * A
        Qd = np.zeros(15)
        Qd[3:6] = self.Kw**2 * dt
        Qd[9:12] = self.qn * dt
        Qd[12:15] = self.qb * dt
        self.P = F @ self.P @ F.T + np.diag(Qd)

    def _update(self, H: Array, innov: Array, Rm: Array) -> None:
        PH = self.P @ H.T
        S = H @ PH + Rm
        K = np.linalg.solve(S, PH.T).T
        self.z = self.z + K @ innov
        IKH = np.eye(15) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ Rm @ K.T
        self._nis = float(innov @ np.linalg.solve(S, innov))

    def update(self, channel: str, z: NDArray[np.float64], t: float) -> None:
        """Correct with GNSS (m, antenna), compass (rad); hold the anemometer reading."""
        if channel == "heading":
            self._psi_meas = float(z[0])
            H = np.zeros((1, 15))
            H[0, 8] = H[0, 5] = 1.0
            innov = np.array([wrap_to_pi(float(z[0]) - self.z[8] - self.z[5])])
            self._update(H, innov, np.array([[self.Rpsi]]))
        elif channel == "gnss":
            c, s = math.cos(self._psi_meas), math.sin(self._psi_meas)
            y = np.array([float(z[0]) - (self.lx * c - self.ly * s),
                          float(z[1]) - (self.lx * s + self.ly * c)])
            H = np.zeros((2, 15))
            H[0, 6] = H[0, 3] = 1.0
            H[1, 7] = H[1, 4] = 1.0
            innov = y - np.array([self.z[6] + self.z[3], self.z[7] + self.z[4]])
            self._update(H, innov, self.Rg * np.eye(2))
        elif channel == "wind":
            self._wind = (float(z[0]), float(z[1]))

    def estimate(self) -> dict[str, float]:
        """LF pose and velocity (SI), and the latest apparent wind when measured."""
        z = self.z
        out = {"x": float(z[6]), "y": float(z[7]), "psi": wrap_to_pi(float(z[8])),
               "u": float(z[9]), "v": float(z[10]), "r": float(z[11])}
        if self._wind is not None:
            out["wind_speed_app"], out["wind_angle_app"] = self._wind
        return out

    def diagnostics(self) -> dict[str, float]:
        """WF estimates (m, m, rad), bias (N, N, N m) and the NIS of the last update."""
        z = self.z
        return {"wave_x": float(z[3]), "wave_y": float(z[4]), "wave_psi": float(z[5]),
                "bias_X": float(z[12]), "bias_Y": float(z[13]), "bias_N": float(z[14]),
                "nis": self._nis}


def make_dp_ekf(plant: Any, section: Mapping[str, Any], scenario: Any) -> DPWaveEKF:
    """Factory of ``dp-ekf`` from the ``[observer]`` table.

    Keys: ``omega0`` (rad/s, one or three; default 2 pi / Tp of the scenario's waves,
    else 0.8), ``sigma_wave`` (three: m, m, deg; default [0.3, 0.3, 0.2]), ``sigma_gnss``
    (m, default the scenario's GNSS white noise, else 0.5), ``sigma_psi`` (deg, default
    0.1), ``q_nu`` (three, default [1e-6, 1e-6, 1e-10]), ``q_b`` (three, default [4e6, 4e6,
    4e10]), ``lambda`` (0.1), ``T_b`` (s, 1000), ``rate_hz``.
    """
    from observers.passive_dp import actuator_force_function

    known = {"type", "rate_hz", "omega0", "sigma_wave", "sigma_gnss", "sigma_psi", "q_nu",
             "q_b", "lambda", "T_b"}
    unknown = set(section) - known
    if unknown:
        raise InputError(f"observer (dp-ekf): unknown key(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(sorted(known))}")
    tau_of = actuator_force_function(plant)  # checks first that the plant is a DP model

    def three(key: str, default: Sequence[float]) -> list[float]:
        v = section.get(key, default)
        return [float(v)] * 3 if isinstance(v, int | float) else [float(a) for a in v]

    waves = scenario.data.get("environment", {}).get("waves")
    w0 = three("omega0", [2.0 * math.pi / waves["tp"] if waves else 0.8] * 3)
    sw = three("sigma_wave", [0.3, 0.3, 0.2])
    sw[2] = math.radians(sw[2])
    gnss = scenario.data.get("sensors", {}).get("gnss", {})
    lever = gnss.get("lever_arm", [0.0, 0.0])
    return DPWaveEKF(plant.mass_matrix, plant.linear_damping(), tau_of,
                     w0, sw, float(section.get("sigma_gnss", gnss.get("noise") or 0.5)),
                     math.radians(float(section.get("sigma_psi", 0.1))),
                     three("q_nu", [1e-6, 1e-6, 1e-10]), three("q_b", [4e6, 4e6, 4e10]),
                     float(section.get("lambda", 0.1)), float(section.get("T_b", 1000.0)),
                     (float(lever[0]), float(lever[1])))
