"""Tests of plants.wind: Fujiwara's regression, apparent wind, wind forces."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from plants.errors import InputError
from plants.wind import (
    apparent_wind,
    fujiwara_coefficients,
    wind_coefficients,
    wind_forces,
)
from workbench.data.records import read_record, shared_data_dir

# Esso Osaka 3 m model geometry (Miyauchi et al. 2022; L_OA = L_pp there)
GEOM = dict(A_T=0.13544, A_L=0.52038, A_OD=0.1423, C=-0.01299, C_BR=-0.06209, H_BR=0.294,
            H_C=0.10359, B=0.48925, L_OA=3.0)


@pytest.fixture(scope="module")
def coeffs():
    return fujiwara_coefficients(**GEOM)


def test_fujiwara_regression_reproduces_reference_check_values(coeffs):
    """Check values of esso_osaka_3m.md ("computed from this geometry ... about"), 4 digits."""
    ref = dict(X0=-0.0105, X1=-0.822, X3=0.0603, X5=0.0446, Y1=1.0582, Y3=0.0023,
               Y5=-0.0153, N1=-0.0307, N2=0.1041, N3=-0.0009)
    got = coeffs.as_dict()
    for key, val in ref.items():
        assert got[key] == pytest.approx(val, abs=1e-4), key


def test_fujiwara_rejects_nonpositive_area():
    bad = dict(GEOM, A_L=0.0)
    with pytest.raises(InputError, match=r"A_L = 0\.0"):
        fujiwara_coefficients(**bad)


def test_head_wind_is_drag_and_beam_wind_pushes_to_leeward(coeffs):
    """Physical signs: head wind (gamma_A = 0) pushes astern; wind from starboard
    (gamma_A = 90 deg) pushes to port, with a sway coefficient ~ -Y1."""
    CX, CY, CN = wind_coefficients(0.0, coeffs)
    assert CX == pytest.approx(coeffs.X0 + coeffs.X1 + coeffs.X3 + coeffs.X5)
    assert CX < -0.5
    assert abs(CY) < 1e-12 and abs(CN) < 1e-12
    _, CY, _ = wind_coefficients(math.pi / 2, coeffs)
    # sin(3*(2pi - pi/2)) = +1, sin(5*(3pi/2)) = -1
    assert CY == pytest.approx(-coeffs.Y1 + coeffs.Y3 - coeffs.Y5)
    assert CY < -1.0


def test_apparent_wind_of_ship_in_calm_air_is_head_wind():
    """Kinematics: a ship at u = 1 m/s with v = 0.2 m/s in calm air feels wind from ahead
    and starboard: U_A = hypot(1, 0.2), gamma_A = atan2(0.2, 1), independent of heading."""
    for psi in (0.0, 1.0, -2.5):
        UA, g = apparent_wind(1.0, 0.2, psi, 0.0, 0.3)
        assert UA == pytest.approx(math.hypot(1.0, 0.2))
        assert g == pytest.approx(math.atan2(0.2, 1.0))


def test_apparent_wind_at_rest_is_true_wind_relative_to_heading():
    """Ship at rest heading east (psi = 90 deg), north wind (from 0): wind from port beam."""
    UA, g = apparent_wind(0.0, 0.0, math.pi / 2, 2.0, 0.0)
    assert UA == pytest.approx(2.0)
    assert g == pytest.approx(1.5 * math.pi)


def test_component_form_equals_atan2_form(coeffs):
    """wind_forces (component form) against the seed's formula with atan2 (1e-6 relative)."""
    rng = np.random.default_rng(1)
    n = 200
    u, v = rng.normal(0.3, 0.3, n), rng.normal(0, 0.1, n)
    psi, dT = rng.uniform(-np.pi, np.pi, n), rng.uniform(0, 2 * np.pi, n)
    UT = rng.uniform(0.2, 3.0, n)
    X, Y, N = wind_forces(u, v, psi, UT, dT, coeffs, GEOM["A_T"], GEOM["A_L"], 3.0)
    UA, g = apparent_wind(u, v, psi, UT, dT)
    CX, CY, CN = wind_coefficients(g, coeffs)
    q = 0.5 * 1.225 * UA**2
    scale = q * GEOM["A_L"]
    np.testing.assert_allclose(X, q * GEOM["A_T"] * CX, atol=1e-6 * scale.max())
    np.testing.assert_allclose(Y, q * GEOM["A_L"] * CY, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(N, q * GEOM["A_L"] * 3.0 * CN, rtol=1e-6, atol=1e-9)


def test_wind_forces_and_jacobian_finite_at_zero_apparent_wind(coeffs):
    """At U_A = 0 (ship at rest, no wind; or moving with the wind) forces vanish and
    the CasADi Jacobian is finite (atan2's derivative would be 0/0)."""
    s = ca.SX.sym("s", 5)
    F = ca.vertcat(*wind_forces(s[0], s[1], s[2], s[3], s[4], coeffs, 0.13544, 0.52038, 3.0))
    fn = ca.Function("f", [s], [F, ca.jacobian(F, s)])
    # second point: ship heading north at 1 m/s, wind 1 m/s from the south (blowing north)
    for point in ([0, 0, 0, 0, 0], [1.0, 0.0, 0.0, 1.0, math.pi]):
        val, jac = fn(point)
        assert np.all(np.isfinite(np.array(val))) and np.all(np.isfinite(np.array(jac)))
        assert np.max(np.abs(np.array(val))) < 1e-9


def _records():
    d = shared_data_dir()
    if d is None:
        return []
    return sorted(d.glob("*/*.csv"))


@pytest.mark.skipif(shared_data_dir() is None, reason="FRT-DS-ESSO records not available "
                    "(../shared/data/frt-ds-esso); set WORKBENCH_FRT_DATA")
def test_apparent_wind_reproduces_recorded_relative_wind():
    """Convention check against every FRT-DS-ESSO record: true wind + (u, v_m, psi) ->
    recorded apparent wind at midship. Measured: speed RMS <= 0.003 m/s, angle RMS
    <= 0.3 deg (where U_A > 0.3 m/s) over all records; bounds 0.01 m/s and 1 deg."""
    worst_U, worst_g, used = 0.0, 0.0, 0
    for path in _records():
        try:
            R = read_record(path)
        except InputError:  # one shared record has trailing empty rows (reader's business)
            continue
        used += 1
        UA, g = apparent_wind(R.u, R.v, R.psi, R.wind_speed, R.wind_dir)
        worst_U = max(worst_U, float(np.sqrt(np.mean((UA - R.wind_speed_rel) ** 2))))
        m = R.wind_speed_rel > 0.3
        d = np.mod(g - R.wind_dir_rel + np.pi, 2 * np.pi) - np.pi
        worst_g = max(worst_g, math.degrees(float(np.sqrt(np.mean(d[m] ** 2)))))
    assert used >= 30
    assert worst_U < 0.01
    assert worst_g < 1.0
