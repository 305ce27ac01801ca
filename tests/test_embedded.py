"""Reduced (embedded) models from full plants: Nomoto by linearisation and by fit, linear 3-DOF."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from plants.errors import InputError
from plants.nomoto import Nomoto1, Nomoto2
from plants.registry import available_ships, load_ship
from workbench.design.linearize import linearize, straight_run
from workbench.design.reduction import (
    departure,
    fitted_nomoto,
    linear_3dof,
    nomoto_model,
    score_along_trajectories,
)


def test_nomoto_of_a_nomoto1_plant_is_itself_and_departs_by_nothing():
    """cargo-nomoto1 (K' = 3.86, T' = 5.15, Fossen 2011 Table 7.3) reduces to itself."""
    full = load_ship("cargo-nomoto1")
    red = nomoto_model(full)
    assert isinstance(red.plant, Nomoto1)
    assert red.plant.p["K_prime"] == pytest.approx(3.86, rel=1e-12)
    assert red.plant.p["T_prime"] == pytest.approx(5.15, rel=1e-12)
    dep = departure(full, red)
    assert dep["rmse_psi"] < 1e-9 and dep["rmse_r"] < 1e-12
    assert red.embedded.info["departure"]["manoeuvre"] == "zigzag 10/10"
    assert dep["reduced_first_overshoot_deg"] == pytest.approx(dep["full_first_overshoot_deg"],
                                                               abs=1e-9)


def test_second_order_reduction_of_nomoto2_returns_its_parameters():
    full = load_ship("cargo-nomoto2")
    red = nomoto_model(full, order=2)
    assert isinstance(red.plant, Nomoto2)
    for k, v in {"K_prime": 3.86, "T1_prime": 5.66, "T2_prime": 0.38, "T3_prime": 0.89}.items():
        assert red.plant.p[k] == pytest.approx(v, rel=1e-9)
    assert departure(full, red)["rmse_psi"] < 1e-9


def test_first_order_reduction_of_nomoto2_departs_but_matches_steady_gain():
    """T = T1 + T2 - T3 keeps K and the low-frequency phase (Nomoto 1956): replayed open
    loop on the 10/10 zig-zag the heading departs (not zero; 3.75 deg RMS when written),
    but by less than half the 10 deg amplitude."""
    full = load_ship("cargo-nomoto2")
    red = nomoto_model(full, order=1)
    dep = departure(full, red)
    assert 1e-3 < dep["rmse_psi"] < 0.5 * math.radians(10)
    assert red.plant.p["T_prime"] == pytest.approx(5.66 + 0.38 - 0.89, rel=1e-9)


def test_fit_to_zigzag_recovers_a_first_order_plant_exactly():
    """Fitting Nomoto1 to the noise-free zig-zag of a Nomoto1 plant returns it."""
    red = fitted_nomoto(load_ship("cargo-nomoto1"))
    assert red.plant.p["K_prime"] == pytest.approx(3.86, rel=1e-4)
    assert red.plant.p["T_prime"] == pytest.approx(5.15, rel=1e-4)


def test_fit_departs_less_than_linearisation_on_the_manoeuvre_it_was_fitted_to():
    """On the 10/10 zig-zag of cargo-nomoto2 the zig-zag-fitted Nomoto1 departs less than
    the linearised T1 + T2 - T3 reduction (it minimises that very error)."""
    full = load_ship("cargo-nomoto2")
    lin = departure(full, nomoto_model(full))
    fit = departure(full, fitted_nomoto(full))
    assert fit["rmse_psi"] < lin["rmse_psi"]


MMG = [s for s in available_ships() if "v" in load_ship(s).state_names
       and "delta" in load_ship(s).input_names]


@pytest.mark.parametrize("ship", MMG)
def test_linear_3dof_has_the_plant_jacobian_and_is_exact_at_the_trim(ship):
    full = load_ship(ship)
    red = linear_3dof(full)
    emb = red.embedded
    assert emb.state_names == ["x", "y", "psi", "u", "v", "r"]
    op = straight_run(full)
    x0 = np.array([0, 0, 0, *red.parameters["nu0"]])
    # trimmed straight run: velocities do not change, position advances at U
    xd = emb.rhs(x0, op.u)
    np.testing.assert_allclose(xd[3:], 0.0, atol=1e-12)
    assert xd[0] == pytest.approx(op.x[full.state_index("u")], rel=1e-12)
    # A of the velocity block equals the (kink-averaged) plant linearisation
    J = emb.jacobian_functions()
    _, A, B = (np.asarray(m, dtype=float) for m in J(x0, op.u))
    ref = linearize(full, op, states=["u", "v", "r"])
    np.testing.assert_allclose(A[3:, 3:], np.asarray(ref.A), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(B[3:], np.asarray(ref.B), rtol=1e-12, atol=1e-15)
    # the CasADi expression evaluates identically with MX arguments (for NMPC / EKF)
    xm, um = ca.MX.sym("x", 6), ca.MX.sym("u", full.nu)
    fmx = ca.Function("fmx", [xm, um], [emb.f(xm, um)])
    np.testing.assert_allclose(np.asarray(fmx(x0, op.u)).ravel(), xd, rtol=1e-12, atol=1e-15)
    emb.discretize(1.0)  # a valid CasADi function name for every ship


def test_linear_3dof_departure_grows_with_the_manoeuvre_amplitude():
    """Linearisation error is higher order in the amplitude: the linear Fossen model of the
    Mariner departs more on a 20/20 than on a 5/5 zig-zag (relative to the amplitude)."""
    full = load_ship("mariner")
    red = linear_3dof(full)
    small = departure(full, red, math.radians(5))
    big = departure(full, red, math.radians(20))
    assert small["rmse_psi"] / 5 < big["rmse_psi"] / 20
    assert small["rmse_psi"] < math.radians(5)


def test_reduction_rejects_bad_order():
    with pytest.raises(InputError, match=r"order = 3: expected 1 or 2"):
        nomoto_model(load_ship("cargo-nomoto1"), order=3)


def test_linear_3dof_embedded_model_drives_the_model_ekf():
    """The reduced model is handed to an observer as a CasADi expression: the model EKF's
    prediction from the trimmed straight run keeps the speed and advances x by U t."""
    from observers.model_ekf import ModelEKF

    full = load_ship("mariner")
    red = linear_3dof(full)
    op = straight_run(full)
    U = op.x[full.state_index("u")]
    ekf = ModelEKF(red.embedded, Q=np.full(6, 1e-6), R={}, P0=np.full(6, 1.0), h=1.0)
    ekf.reset({n: float(op.x[full.state_index(n)]) for n in ("x", "y", "psi", "u", "v", "r")})
    for _ in range(10):
        ekf.predict(1.0, {"delta": float(op.u[0])})
    est = ekf.estimate()
    assert est["u"] == pytest.approx(U, rel=1e-9)
    assert est["x"] == pytest.approx(10 * U, rel=1e-9)
    assert est["y"] == pytest.approx(10 * op.x[full.state_index("v")], abs=1e-9)



def test_berthing_fit_is_kept_per_process_and_pool_and_equal_to_a_fresh_fit(monkeypatch):
    """The berthing factory keeps the reduced model per process: a build for a plant of
    the same content, the same wind and the same native thread pools gets the kept fit
    (the same CasADi function, a new ``info`` of its own). Reference: the fit made
    afresh (the store emptied) serialises to the same function bit for bit; a fit under
    other thread pools (the least-squares round-off depends on the BLAS thread count)
    is not shared. The fit here has 2000 points (the factory's 20000 are the same code)."""
    from workbench.design import reduction
    from workbench.sim.factories import berthing_nmpc as factory
    from workbench.sim.scenario import load_scenario
    from workbench.sim.threads import pinned_threads, pool_threads

    fit = reduction.fit_berthing_model
    monkeypatch.setattr(reduction, "fit_berthing_model",
                        lambda plant, w: fit(plant, w, samples=2000))
    monkeypatch.setattr(factory, "_FITS", factory.BoundedCache(8))
    sc = load_scenario("esso-berthing-nmpc")
    section = sc.data["controller"]

    def model():
        return factory.berthing_embedded_model(load_ship("esso-osaka-3m"), section, sc)

    with pinned_threads({}):
        a, b = model(), model()
        pinned = pool_threads()
    assert b.f is a.f and b.info == a.info and b.info is not a.info
    b.info["held_out"] = {}
    with pinned_threads({}):
        assert "held_out" not in model().info
    unpinned = model()
    assert (unpinned.f is a.f) == (pool_threads() == pinned)
    monkeypatch.setattr(factory, "_FITS", factory.BoundedCache(8))
    with pinned_threads({}):
        fresh = model()
    assert fresh.f is not a.f and fresh.f.serialize() == a.f.serialize()
    assert fresh.info == a.info and a.info["samples"] == 2000


def test_score_along_trajectories_refuses_logs_without_two_valid_ticks():
    """R^2 over the logged ticks needs at least two samples: logs whose runs failed at
    their first tick give a clear error naming the count, not a CasADi map error."""
    from types import SimpleNamespace

    plant = load_ship("esso-osaka-3m")
    model = linear_3dof(plant, speed=0.2).embedded
    names = list(plant.state_names)
    empty = SimpleNamespace(n_valid=0, state_names=names, X=np.zeros((5, plant.nx)),
                            U_act=np.zeros((5, plant.nu)), W=np.zeros((5, plant.nw)))
    with pytest.raises(InputError, match=r"logs hold 0 valid tick\(s\) in all; expected at "
                                         r"least 2"):
        score_along_trajectories(model, plant, [empty])
    one = SimpleNamespace(**{**vars(empty), "n_valid": 1})
    with pytest.raises(InputError, match=r"logs hold 1 valid tick"):
        score_along_trajectories(model, plant, [one])
