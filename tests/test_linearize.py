"""Trim, exact linearisation, course stability, Nomoto extraction and frequency analysis."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from controllers.pid import pole_placement
from plants.errors import InputError
from plants.nomoto import Norrbin
from plants.parameters import ParameterSet
from plants.registry import available_ships, load_ship
from workbench.cli import main
from workbench.design.analysis import (
    bode_data,
    closed_loop,
    loop_transfer,
    margins,
    natural_frequency_from_bandwidth,
    root_locus,
)
from workbench.design.linearize import (
    TrimError,
    course_stability,
    dynamic_states,
    linearize,
    modes,
    nomoto_from_plant,
    stability_sweep,
    steady_turn,
    straight_run,
    trim,
    user_point,
)

SHIPS = available_ships()
RUDDER_SHIPS = [s for s in SHIPS if "delta" in load_ship(s).input_names]


def _fd_columns(g, z, eps):
    """Central, forward and backward differences of g at z, one column per component."""
    cols = []
    for i in range(z.size):
        h = eps * max(1.0, abs(z[i]))
        e = np.zeros(z.size)
        e[i] = h
        g0, gp, gm = g(z), g(z + e), g(z - e)
        cols.append(((gp - gm) / (2 * h), (gp - g0) / h, (g0 - gm) / h))
    return cols


def _assert_matches_fd(exact, cols, scale):
    """Each exact element lies between the one-sided differences (equal to the central one
    where the model is smooth). MMG models have kinks at v = r = 0 (|v|, |r| terms, the
    rudder's flow-straightening gamma_R that differs for beta_R < 0 and > 0, Yasukawa &
    Yoshimura 2015), where AD returns one generalised derivative per term."""
    for i, (c, f, b) in enumerate(cols):
        lo = np.minimum(np.minimum(c, f), b) - 1e-5 * scale - 1e-4 * np.abs(c)
        hi = np.maximum(np.maximum(c, f), b) + 1e-5 * scale + 1e-4 * np.abs(c)
        col = exact[:, i]
        assert np.all((col >= lo) & (col <= hi)), (
            f"column {i}: exact {col} vs central {c}, fwd {f}, bwd {b}")


@pytest.mark.parametrize("ship", SHIPS)
def test_linearisation_matches_finite_differences_at_straight_run_and_off_trim(ship):
    """Exact (AD) A, B against finite differences on every ship, at the trim and off it."""
    plant = load_ship(ship)
    op = straight_run(plant)
    rng = np.random.default_rng(7)
    # a perturbed point too, so cross-couplings that vanish at the trim are exercised
    x1 = op.x.copy()
    for n in dynamic_states(plant):
        i = plant.state_index(n)
        x1[i] += 0.05 * (abs(op.x[i]) + 0.01) * rng.standard_normal()
    x1[plant.state_index("psi")] = 0.3
    for x in (op.x, x1):
        ca = _fd_columns(lambda z: plant.rhs(z, op.u), x, 1e-6)
        cb = _fd_columns(lambda z, x=x: plant.rhs(x, z), op.u.copy(), 1e-6)
        central_a = [(c, c, c) for c, _, _ in ca]
        central_b = [(c, c, c) for c, _, _ in cb]
        # default (kink-averaged) linearisation = central differences everywhere
        sys = linearize(plant, user_point(plant, x, op.u))
        A, B = np.asarray(sys.A), np.asarray(sys.B)
        _assert_matches_fd(A, central_a, np.max(np.abs(A)) + 1e-12)
        _assert_matches_fd(B, central_b, np.max(np.abs(B)) + 1e-12)
        assert list(sys.state_labels) == plant.state_names
        assert list(sys.input_labels) == plant.input_names
        # the raw AD value lies between the one-sided differences
        raw = linearize(plant, user_point(plant, x, op.u), kinks="exact")
        _assert_matches_fd(np.asarray(raw.A), ca, np.max(np.abs(A)) + 1e-12)
        _assert_matches_fd(np.asarray(raw.B), cb, np.max(np.abs(B)) + 1e-12)


@pytest.mark.parametrize("ship", SHIPS)
def test_straight_run_trim_residual_vanishes(ship):
    """The Newton-polished straight run is an equilibrium of the dynamic states."""
    plant = load_ship(ship)
    op = straight_run(plant)
    xd = plant.rhs(op.x, op.u)
    for n in dynamic_states(plant):
        assert abs(xd[plant.state_index(n)]) * plant.time_scale() < 1e-8


def test_nomoto1_plant_returns_its_own_parameters():
    """cargo-nomoto1: K' = 3.86, T' = 5.15 (Fossen 2011 Table 7.3, first-order reduction)."""
    nom = nomoto_from_plant(load_ship("cargo-nomoto1"))
    assert nom.K_prime == pytest.approx(3.86, rel=1e-10)
    assert nom.T_prime == pytest.approx(5.15, rel=1e-10)
    assert nom.T1 == pytest.approx(5.15 * 161.0 / 7.7, rel=1e-10)
    assert nom.T2 == 0.0 and nom.T3 == 0.0


@pytest.mark.parametrize(
    "ship, K, T1, T2, T3",
    [
        # Astrom & Kallstrom (1976), Fossen (2011) Table 7.3; K' sign in workbench convention
        ("cargo-nomoto2", 3.86, 5.66, 0.38, 0.89),
        ("tanker-nomoto2", -0.83, -2.88, 0.38, 1.07),
    ],
)
def test_nomoto2_plants_return_their_own_parameters(ship, K, T1, T2, T3):
    nom = nomoto_from_plant(load_ship(ship))
    tl = 1.0 / nom.speed * nom.length
    assert nom.K_prime == pytest.approx(K, rel=1e-9)
    assert nom.T1 / tl == pytest.approx(T1, rel=1e-9)
    assert nom.T2 / tl == pytest.approx(T2, rel=1e-9)
    assert nom.T3 / tl == pytest.approx(T3, rel=1e-9)
    assert nom.T_prime == pytest.approx(T1 + T2 - T3, rel=1e-9)


def test_course_unstable_tanker_has_negative_K_and_T_and_unstable_verdict():
    """Fully loaded tanker (Fossen 2011 Table 7.3): T1' = -2.88 < 0 -> course unstable."""
    plant = load_ship("tanker-nomoto2")
    cs = course_stability(plant)
    nom = nomoto_from_plant(plant)
    assert not cs.stable
    assert nom.K < 0 and nom.T < 0
    # slowest eigenvalue -1/T1 (analytic), and index 1/(T1' T2') < 0
    assert cs.slowest.real == pytest.approx(-1.0 / nom.T1, rel=1e-9)
    assert cs.stability_index == pytest.approx(1.0 / (-2.88 * 0.38), rel=1e-9)
    stable = course_stability(load_ship("cargo-nomoto2"))
    assert stable.stable and stable.stability_index == pytest.approx(1 / (5.66 * 0.38), rel=1e-9)


def _norrbin(n1=-1.0, n3=0.5, K=1.0, T=2.0):
    vals = {"L": 100.0, "B": 15.0, "U0": 5.0, "delta_max": math.radians(35.0),
            "delta_rate": math.radians(2.32), "K_prime": K, "T_prime": T, "n1": n1, "n3": n3}
    return Norrbin(ParameterSet("norrbin-test", "norrbin", "nomoto", vals))


@pytest.mark.parametrize("rp", [0.3, 0.6, 1.0, 1.3])
def test_verdict_changes_sign_where_norrbin_theory_says(rp):
    """Unstable Norrbin ship (n1 = -1, n3 = 0.5): around a steady turn r', the local
    eigenvalue is -(n1 + 3 n3 r'^2) U/(T' L), so the verdict flips at
    |r'| = 1/sqrt(3 n3) = 0.8165 (Bech's reverse spiral; Norrbin 1963)."""
    plant = _norrbin()
    U, L = 5.0, 100.0
    r = rp * U / L
    delta = (-1.0 * rp + 0.5 * rp**3) / 1.0  # steady state of K' delta = n1 r' + n3 r'^3
    op = steady_turn(plant, delta, r_guess=r)
    assert op.x[3] == pytest.approx(r, rel=1e-9)
    cs = course_stability(plant, op)
    lam = -(-1.0 + 3 * 0.5 * rp**2) / 2.0 * U / L
    assert cs.slowest.real == pytest.approx(lam, rel=1e-8)
    assert cs.stable == (rp > 1 / math.sqrt(1.5))


def test_steady_turn_of_first_order_nomoto_is_K_delta():
    """T r' + r = K delta: steady yaw rate K delta (Nomoto 1956)."""
    plant = load_ship("cargo-nomoto1")
    d = math.radians(10)
    op = steady_turn(plant, d)
    assert op.info["yaw_rate"] == pytest.approx(plant.K * d, rel=1e-10)


@pytest.mark.parametrize("ship", [s for s in RUDDER_SHIPS if "v" in load_ship(s).state_names])
def test_steady_turn_of_mmg_ships_is_an_equilibrium_turning_starboard(ship):
    """Positive rudder -> positive (starboard) steady yaw rate; residual below tolerance."""
    plant = load_ship(ship)
    op = steady_turn(plant, math.radians(20))
    assert op.info["yaw_rate"] > 0
    xd = plant.rhs(op.x, op.u)
    for n in dynamic_states(plant):
        assert abs(xd[plant.state_index(n)]) * plant.time_scale() < 1e-8


def test_trim_failure_is_an_error_with_the_residual():
    plant = _norrbin()
    x0, u0 = plant.straight_run(5.0)
    u0[0] = -0.4
    x0[3] = 0.04
    with pytest.raises(TrimError, match=r"did not converge in 1 iterations: residual dr/dt = "):
        trim(plant, x0, u0, ["r"], max_iter=1, tol=1e-14)


def test_trim_rejects_non_square_systems_and_unknown_names():
    plant = load_ship("cargo-nomoto2")
    x0, u0 = plant.straight_run(7.7)
    with pytest.raises(InputError, match=r"1 unknowns .* but 2 equations"):
        trim(plant, x0, u0, ["r"])
    with pytest.raises(InputError, match=r"state 'w' is not a state of cargo-nomoto2"):
        trim(plant, x0, u0, ["w", "q"])


def test_steady_turn_rejects_rudder_beyond_the_limit():
    with pytest.raises(InputError, match=r"rudder = 40 deg is beyond the rudder limit"):
        steady_turn(load_ship("cargo-nomoto1"), math.radians(40))


def test_modes_of_nomoto2_are_minus_inverse_time_constants():
    plant = load_ship("cargo-nomoto2")
    m = modes(linearize(plant, states=["r", "q"]))
    tl = 161.0 / 7.7
    np.testing.assert_allclose(np.sort(m.time_constants), np.sort([5.66 * tl, 0.38 * tl]),
                               rtol=1e-9)
    assert m.dominant_states[0] in ("r", "q")


def test_linearize_outputs_select_states():
    sys = linearize(load_ship("cargo-nomoto1"), outputs=["psi", "r"])
    assert list(sys.output_labels) == ["psi", "r"]
    np.testing.assert_array_equal(np.asarray(sys.C), [[0, 0, 1, 0], [0, 0, 0, 1]])
    with pytest.raises(InputError, match=r"output 'u' is not among the kept states"):
        linearize(load_ship("cargo-nomoto1"), outputs=["u"])


@pytest.mark.parametrize("ship", [s for s in RUDDER_SHIPS if "v" in load_ship(s).state_names])
def test_sweep_verdict_agrees_with_nomoto_sign_and_stability_index(ship):
    """Invariant: stable <=> T1 > 0 <=> det of the sway-yaw block > 0 (Abkowitz 1964),
    for a 3-DOF ship whose surge mode is stable, at several speeds."""
    plant = load_ship(ship)
    U = plant.service_speed
    try:
        plant.straight_run(0.6 * U)
        speeds = [0.6 * U, U]
    except InputError:  # no propeller (Abkowitz Mariner): one equilibrium speed only
        speeds = [U]
    for row in stability_sweep(plant, speeds):
        assert row["course_stable"] == (row["T1"] > 0) == (row["stability_index"] > 0)


def test_pid_pole_placement_formulas_fossen():
    """Fossen (2021) Sec. 15.3: Kp = T wn^2/K, Kd = (2 zeta wn T - 1)/K, Ki = wn Kp/10."""
    g = pole_placement(0.2, 50.0, 0.05, 0.8)
    assert g.Kp == pytest.approx(50 * 0.05**2 / 0.2)
    assert g.Kd == pytest.approx((2 * 0.8 * 0.05 * 50 - 1) / 0.2)
    assert g.Ki == pytest.approx(0.05 * g.Kp / 10)


@pytest.mark.parametrize("K, T", [(0.1846, 107.68), (-0.0192, -154.26)])
def test_exact_pid_places_the_three_closed_loop_poles(K, T):
    """Closed loop of C(s) K/(s (T s + 1)): poles at -zeta wn +- j wn sqrt(1 - zeta^2), -wn/10."""
    wn, z = 0.05, 0.9
    g = pole_placement(K, T, wn, z, exact=True)
    from workbench.design.nomoto import NomotoParameters

    nom = NomotoParameters(K, T, 0.0, 0.0, T, 0, 0, 1, 1)
    poles = np.sort_complex(closed_loop(loop_transfer(nom.transfer_function(), g)).poles())
    want = np.sort_complex([-z * wn + 1j * wn * math.sqrt(1 - z * z),
                            -z * wn - 1j * wn * math.sqrt(1 - z * z), -wn / 10])
    np.testing.assert_allclose(poles, want, rtol=1e-6, atol=1e-9)


def test_margins_of_textbook_loop():
    """L = 1/(s (s + 1)): crossover sqrt((sqrt(5) - 1)/2) = 0.786 rad/s, PM = 51.83 deg,
    infinite gain margin (phase tends to -180 deg only as w -> inf); analytic."""
    import control

    L = control.tf([1], [1, 1, 0])
    m = margins(L)
    wc = math.sqrt((math.sqrt(5) - 1) / 2)
    assert m["w_gain_crossover"] == pytest.approx(wc, rel=1e-4)
    assert m["phase_margin_deg"] == pytest.approx(180 - 90 - math.degrees(math.atan(wc)),
                                                  rel=1e-4)
    assert math.isinf(m["gain_margin"]) and m["closed_loop_stable"]
    b = bode_data(L, [wc])
    assert b["mag"][0] == pytest.approx(1.0, rel=1e-6)
    # root locus of 1 + k/(s(s+1)): poles -1/2 +- j sqrt(k - 1/4) for k > 1/4
    rl = root_locus(L, [1.0, 4.0])
    np.testing.assert_allclose(rl[1], np.sort_complex([-0.5 - 1j * math.sqrt(3.75),
                                                        -0.5 + 1j * math.sqrt(3.75)]))


def test_bandwidth_to_natural_frequency():
    """zeta = 1/sqrt(2): wb = wn (Fossen 2021, Sec. 15.3 formula)."""
    assert natural_frequency_from_bandwidth(0.1, 1 / math.sqrt(2)) == pytest.approx(0.1)
    with pytest.raises(InputError, match=r"zeta = -1: expected a finite number > 0"):
        natural_frequency_from_bandwidth(0.1, -1)


def test_pid_rejects_zero_gain():
    with pytest.raises(InputError, match=r"K = 0.0: expected a finite number non-zero"):
        pole_placement(0.0, 10.0, 0.1, 1.0)


def test_cli_linearize_json_keys(capsys):
    assert main(["linearize", "--ship", "cargo-nomoto2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for k in ("states", "inputs", "A", "B", "C", "D", "eigenvalues", "course_stable", "nomoto"):
        assert k in doc
    assert set(doc["nomoto"]) == {"K", "T1", "T2", "T3", "T", "K_prime", "T_prime"}
    assert doc["nomoto"]["K_prime"] == pytest.approx(3.86, rel=1e-9)
    assert all(len(p) == 2 for p in doc["eigenvalues"])
    assert doc["course_stable"] is True


def test_cli_linearize_error_names_the_speed(capsys):
    assert main(["linearize", "--ship", "cargo-nomoto2", "--speed", "3", "--json"]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert "speed = 3.0 m/s" in doc["error"]
