"""Heading wave filter: a Kalman filter with a wave model and a Nomoto ship model.

The measured heading is the sum of the low-frequency (LF) heading of the
manoeuvring model and a wave-frequency (WF) oscillation. The filter's process
model (T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control,
2nd ed., Wiley 2021, Sec. 10.2 for the linear wave model; the Kalman-filter
wave filter of Balchen, Jenssen and Saelid (1976) and Fossen's heading autopilot
with wave filtering, Ch. 13) is::

    xi1' = xi2
    xi2' = -w0^2 xi1 - 2 lambda w0 xi2 + Kw w1      (WF heading psi_w = xi2)
    psi' = r
    r'   = -r / T + K (delta + b) / T + w2           (first-order Nomoto)
    b'   = w3                                       (rudder bias, random walk)
    y    = psi + xi2 + v                            (compass)

so the WF part has the transfer function h(s) = Kw s / (s^2 + 2 lambda w0 s + w0^2)
from unit white noise; its stationary standard deviation is Kw / sqrt(4 lambda w0),
which sets Kw from the expected WF heading amplitude ``sigma_wave``. The model is
linear and time-invariant: it is discretised exactly once (matrix exponential;
the process noise by Van Loan's method) and run as a discrete Kalman filter. The
estimate handed to the controller is the LF heading ``psi`` and yaw rate ``r``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from observers.base import Observer
from plants.angles import wrap_to_pi
from plants.errors import InputError

__all__ = ["HeadingWaveFilter", "make_heading_wave_filter", "wave_model_matrices"]

Array = NDArray[np.float64]


def wave_model_matrices(omega0: float, lam: float) -> tuple[Array, Array]:
    """A_w and C_w of the second-order linear wave model (Fossen 2021 Sec. 10.2).

    Parameters
    ----------
    omega0 : float
        Peak (encounter) frequency, rad/s.
    lam : float
        Relative damping of the wave model, -.

    Returns
    -------
    A_w : ndarray, shape (2, 2)
    C_w : ndarray, shape (2,)
        Output row: the WF motion is the second state.
    """
    return np.array([[0.0, 1.0], [-omega0**2, -2.0 * lam * omega0]]), np.array([0.0, 1.0])


class HeadingWaveFilter(Observer):
    """Discrete Kalman filter with WF states; estimate = LF heading and yaw rate.

    Parameters
    ----------
    K, T : float
        Nomoto gain (1/s) and time constant (s).
    omega0 : float
        Wave-model peak frequency (the encounter frequency), rad/s.
    dt : float
        Filter period, s.
    lam : float
        Wave-model damping.
    sigma_wave : float
        Expected standard deviation of the WF heading, rad.
    sigma_psi : float
        Compass noise standard deviation, rad.
    q_r : float
        Yaw-acceleration process noise spectral density, (rad/s^2)^2 s.
    q_b : float
        Rudder-bias drift spectral density, rad^2/s.
    """

    measurements = ("heading",)
    outputs = ("psi", "r")

    def __init__(self, K: float, T: float, omega0: float, dt: float, lam: float = 0.1,
                 sigma_wave: float = math.radians(0.5), sigma_psi: float = math.radians(0.2),
                 q_r: float = 1e-9, q_b: float = 1e-8, wave_states: bool = True) -> None:
        for name, v in (("K", K), ("T", T), ("omega0", omega0), ("dt", dt), ("lam", lam),
                        ("sigma_wave", sigma_wave), ("sigma_psi", sigma_psi)):
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"heading-wave-filter: {name} = {v!r}: expected a finite "
                                 "number > 0")
        for name, v in (("q_r", q_r), ("q_b", q_b)):
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"heading-wave-filter: {name} = {v!r}: expected >= 0")
        Aw, _ = wave_model_matrices(omega0, lam)
        Kw = sigma_wave * math.sqrt(4.0 * lam * omega0)
        A = np.zeros((5, 5))
        A[:2, :2] = Aw
        A[2, 3] = 1.0
        A[3, 3] = -1.0 / T
        A[3, 4] = K / T
        Bu = np.zeros(5)
        Bu[3] = K / T
        E = np.zeros((5, 3))
        E[1, 0], E[3, 1], E[4, 2] = Kw, 1.0, 1.0
        Qc = np.diag([1.0, q_r, q_b])
        n = 5
        # exact discretisation of (A, Bu) and Van Loan's integral of the process noise
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = -A
        M[:n, n:] = E @ Qc @ E.T
        M[n:, n:] = A.T
        Ev = expm(M * dt)
        self.Phi = Ev[n:, n:].T
        self.Qd = self.Phi @ Ev[:n, n:]
        Maug = np.zeros((n + 1, n + 1))
        Maug[:n, :n] = A
        Maug[:n, n] = Bu
        self.Gam = expm(Maug * dt)[:n, n]
        self.H = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
        self.R = sigma_psi**2
        self.params = {"K": K, "T": T, "omega0": omega0, "lam": lam, "Kw": Kw, "dt": dt}
        self._P0 = np.diag([(2 * sigma_wave / omega0) ** 2, (2 * sigma_wave) ** 2,
                            math.radians(2.0) ** 2, math.radians(0.1) ** 2,
                            math.radians(2.0) ** 2])
        self.wave_states = bool(wave_states)
        if not self.wave_states:
            # the same Kalman filter without the WF states (the fair baseline: the
            # ship model, bias and compass noise alike; the WF states are decoupled
            # from the rest in A, so removing them leaves the other blocks exact)
            keep = np.array([2, 3, 4])
            self.Phi = self.Phi[np.ix_(keep, keep)]
            self.Qd = self.Qd[np.ix_(keep, keep)]
            self.Gam = self.Gam[keep]
            self.H = self.H[keep]
            self._P0 = self._P0[np.ix_(keep, keep)]
        self._i = 0 if not self.wave_states else 2   # index of psi in z
        self.reset({})

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start at the initial ``psi`` and ``r`` (rad, rad/s), no waves, zero bias."""
        z = np.array([0.0, 0.0, float(initial.get("psi", 0.0)),
                      float(initial.get("r", 0.0)), 0.0])
        self.z = z if self.wave_states else z[2:]
        self.P = self._P0.copy()
        self._nis = math.nan

    def predict(self, dt: float, inputs: Mapping[str, float]) -> None:
        """Propagate one filter period with the applied rudder ``delta``."""
        if abs(dt - self.params["dt"]) > 1e-9:
            raise InputError(f"heading-wave-filter: predict dt = {dt!r} s: the filter is "
                             f"discretised for {self.params['dt']!r} s")
        self.z = self.Phi @ self.z + self.Gam * float(inputs.get("delta", 0.0))
        self.P = self.Phi @ self.P @ self.Phi.T + self.Qd

    def update(self, channel: str, z: NDArray[np.float64], t: float) -> None:
        """Correct with a compass reading (rad); other channels are ignored."""
        if channel != "heading":
            return
        H = self.H
        innov = wrap_to_pi(float(z[0]) - float(H @ self.z))
        PH = self.P @ H
        S = float(H @ PH) + self.R
        Kg = PH / S
        self.z = self.z + Kg * innov
        IKH = np.eye(H.size) - np.outer(Kg, H)
        self.P = IKH @ self.P @ IKH.T + self.R * np.outer(Kg, Kg)
        self._nis = innov * innov / S

    def estimate(self) -> dict[str, float]:
        """LF heading ``psi`` (rad, wrapped) and yaw rate ``r`` (rad/s)."""
        i = self._i
        return {"psi": wrap_to_pi(float(self.z[i])), "r": float(self.z[i + 1])}

    def diagnostics(self) -> dict[str, float]:
        """WF heading estimate ``psi_wave`` (rad), rudder bias ``bias`` (rad), ``nis``."""
        return {"psi_wave": float(self.z[1]) if self.wave_states else 0.0,
                "bias": float(self.z[-1]), "nis": self._nis}

    def frequency_response(self, omega: Array) -> Array:
        """Steady-state transfer from measured heading to the LF estimate ``psi``.

        The filter with its steady-state gain is linear; this is the discrete
        transfer function from the compass reading y to psi_hat at ``omega`` rad/s
        (rudder held at zero), the gain of the wave filter at each frequency.

        Parameters
        ----------
        omega : ndarray
            Frequencies, rad/s (below the Nyquist frequency pi/dt).

        Returns
        -------
        ndarray of complex
        """
        from scipy.linalg import solve_discrete_are

        Phi, H = self.Phi, self.H
        P = solve_discrete_are(Phi.T, H[:, None], self.Qd, np.array([[self.R]]))
        Kg = P @ H / (H @ P @ H + self.R)
        # update-after-predict: z+ = (I - K H) Phi z+_prev + K y
        n = H.size
        A = (np.eye(n) - np.outer(Kg, H)) @ Phi
        out = []
        for w in np.atleast_1d(omega):
            zinv = np.exp(1j * w * self.params["dt"])
            x = np.linalg.solve(zinv * np.eye(n) - A, zinv * Kg)
            out.append(x[self._i])
        return np.array(out)


def make_heading_wave_filter(plant: Any, section: Mapping[str, Any], scenario: Any,
                             nomoto: Callable[[float], tuple[float, float, str]] | None = None,
                             ) -> HeadingWaveFilter:
    """Factory of ``heading-wave-filter`` from the ``[observer]`` table.

    Keys: ``omega0`` (rad/s, required: the encounter peak frequency), ``lambda``
    (default 0.1), ``sigma_wave`` (deg, default 0.5), ``sigma_psi`` (deg, default 0.2),
    ``q_r``, ``q_b``, ``K`` (1/s) and ``T`` (s) (default: ``nomoto(U/L)``, the
    plant's Nomoto model matched at U/L, as the ``heading-pid`` controller's), ``rate_hz``,
    ``wave_states`` (bool, default true; false: the same Kalman filter without the
    wave model, the fair baseline of the wave filtering).
    The observer may not import the workbench: the scenario factory in
    :mod:`workbench.sim.factories.controllers` passes ``nomoto``.
    """
    known = {"type", "rate_hz", "omega0", "lambda", "sigma_wave", "sigma_psi", "q_r", "q_b",
             "K", "T", "wave_states"}
    unknown = set(section) - known
    if unknown:
        raise InputError(f"observer (heading-wave-filter): unknown key(s) "
                         f"{', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    if "omega0" not in section:
        raise InputError("observer (heading-wave-filter): omega0 (rad/s, the wave encounter "
                         "peak frequency) is required")
    if ("K" in section) != ("T" in section):
        given = "K" if "K" in section else "T"
        raise InputError(f"observer.{given} = {section[given]!r} given alone: expected K (1/s) "
                         "and T (s) together, or neither (the plant's Nomoto model)")
    if "K" in section and "T" in section:
        K, T = float(section["K"]), float(section["T"])
    elif nomoto is not None:
        K, T, _ = nomoto(1.0 / plant.time_scale())
    else:
        raise InputError("observer (heading-wave-filter): give K (1/s) and T (s), or a "
                         "Nomoto model of the plant")
    rate = float(section.get("rate_hz", scenario.data.get("controller", {}).get("rate_hz", 10.0)))
    return HeadingWaveFilter(
        K, T, float(section["omega0"]), 1.0 / rate, float(section.get("lambda", 0.1)),
        math.radians(float(section.get("sigma_wave", 0.5))),
        math.radians(float(section.get("sigma_psi", 0.2))),
        float(section.get("q_r", 1e-9)), float(section.get("q_b", 1e-8)),
        bool(section.get("wave_states", True)))
