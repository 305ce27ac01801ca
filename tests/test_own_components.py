"""A user's own observer, controller and plant objects: protocol checks before the run.

An observer written to the documented protocol without any optional method (here a
filterpy Kalman filter with no ``diagnostics`` and no ``rate_hz``) runs in ``wb.run``
and in a process campaign; a missing or wrong method is one error naming the object,
the method and the protocol, raised when the run is built (no simulation time spent).
"""

from __future__ import annotations

import json
import math
import os

import pytest

import workbench as wb
from plants.errors import InputError

FAST = "cargo-nomoto2-heading"  # Nomoto cargo ship, heading steps of 20 and -10 deg

# As a notebook cell defines it (module __main__): campaigns must carry it by value.
FILTERPY_OBSERVER = '''
import math
import numpy as np
from filterpy.kalman import KalmanFilter


class FilterpyHeading:
    """Heading and yaw rate from the compass and the rate gyro, filterpy's linear KF.

    Only the required methods: no diagnostics(), no rate_hz (the scenario's rate)."""

    measurements = ("heading", "rot")

    def __init__(self, q=1e-6, r_psi=0.1, r_rot=0.05):
        """q: yaw acceleration noise (rad^2/s^3); r_psi, r_rot: noise std (deg, deg/s)."""
        self.q, self.r_psi, self.r_rot = q, math.radians(r_psi), math.radians(r_rot)

    def reset(self, initial):
        """A fresh filter at the initial state (rad, rad/s)."""
        self.kf = KalmanFilter(dim_x=2, dim_z=1)
        self.kf.x = np.array([initial["psi"], initial.get("r", 0.0)])
        self.kf.P = np.diag([0.01, 1e-4])

    def predict(self, dt, inputs):
        """Constant yaw rate over dt (s); the inputs are not used."""
        self.kf.F = np.array([[1.0, dt], [0.0, 1.0]])
        self.kf.Q = self.q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        self.kf.predict()

    def update(self, channel, z, t):
        """One reading: z is the channel's array (rad or rad/s)."""
        if channel == "heading":  # innovation on the circle
            psi = self.kf.x[0]
            z_psi = psi + (z[0] - psi + math.pi) % (2 * math.pi) - math.pi
            self.kf.update(np.array([z_psi]), R=self.r_psi**2, H=np.array([[1.0, 0.0]]))
        elif channel == "rot":
            self.kf.update(np.array([z[0]]), R=self.r_rot**2, H=np.array([[0.0, 1.0]]))

    def estimate(self):
        return {"psi": float(self.kf.x[0]), "r": float(self.kf.x[1])}
'''


def _observer_class():
    ns: dict = {"__name__": "__main__"}
    exec(compile(FILTERPY_OBSERVER, "<notebook cell>", "exec"), ns)
    return ns["FilterpyHeading"]


def test_the_filterpy_observer_is_39_lines_and_has_no_optional_method():
    cls = _observer_class()
    assert len(FILTERPY_OBSERVER.strip().splitlines()) == 39
    assert not hasattr(cls, "diagnostics") and not hasattr(cls, "rate_hz")


def test_a_filterpy_observer_without_diagnostics_runs_and_filters():
    # reference: the same scenario with the direct observer (the raw compass); a Kalman
    # filter of the compass and the gyro must not track worse than the raw readings
    obs = _observer_class()()
    res = wb.run(FAST, observer=obs, duration=200.0, seed=2, progress=False)
    raw = wb.run(FAST, duration=200.0, seed=2, progress=False)
    assert res.status == "ok", res.message
    assert not any(n.startswith("obs.") for n in res.log.names())  # nothing to log: no column
    err, err_raw = res.metrics["heading_error_rms_deg"], raw.metrics["heading_error_rms_deg"]
    assert math.isfinite(err) and err <= 1.05 * err_raw, (err, err_raw)
    assert res.metrics["est_psi_rms_deg"] < raw.metrics["est_psi_rms_deg"]


def test_a_filterpy_observer_runs_in_a_process_campaign():
    obs = _observer_class()()
    camp = wb.campaign(FAST, observer=obs, runs=1, duration=30.0, executor="processes",
                       workers=1, progress=False, vary={"sensors.heading.noise": [0.1, 0.3]})
    assert camp.counts["ok"] == 2, [r.get("message") for r in camp.records]
    assert all(r["worker"].split(":")[1] != str(os.getpid()) for r in camp.records)


def test_optional_reset_may_be_absent_but_not_broken():
    # without reset(initial) the observer starts from its per-run copy; a reset that is
    # not a method is refused
    cls = _observer_class()
    body = {k: v for k, v in vars(cls).items() if k not in ("__dict__", "__weakref__", "reset")}

    def init(self):
        cls.__init__(self)
        cls.reset(self, {"psi": 0.0, "r": 0.0})  # the scenario starts at psi = 0

    NoReset = type("NoReset", (), {**body, "__init__": init})
    res = wb.run(FAST, observer=NoReset(), duration=60.0, seed=2, progress=False)
    ref = wb.run(FAST, observer=cls(), duration=60.0, seed=2, progress=False)
    # same start, same run: bit for bit (JSON text: a NaN figure equals itself)
    assert res.status == "ok" and json.dumps(res.metrics, sort_keys=True) == json.dumps(ref.metrics, sort_keys=True)
    Broken = type("Broken", (), {**body, "__init__": init, "reset": None})
    with pytest.raises(InputError, match=r"observer = Broken object: reset = None is not a "
                                         r"method; the observer protocol"):
        wb.run(FAST, observer=Broken(), duration=10.0, progress=False)


class _Counting:
    """A controller that counts its steps (to prove no simulation time was spent)."""

    commands = ("delta",)
    steps = 0

    def step(self, t, estimate, reference):
        type(self).steps += 1
        return {"delta": 0.0}


@pytest.mark.parametrize(("bad", "match"), [
    ("no_predict", r"observer = Bad object: no method predict\(dt, inputs\) of the observer "
                   r"protocol \(observers.base.Observer"),
    ("update_two_args", r"observer = Bad object: update\(channel, z\) cannot be called as "
                        r"update\(channel, z, t\)"),
    ("estimate_attr", r"observer = Bad object: estimate = \{\} is not a method"),
    ("sonar", r"observer = Bad object: measurements \['sonar'\] are not sensor channels"),
])
def test_a_wrong_observer_is_refused_before_the_run(bad, match):
    cls = _observer_class()
    body = dict(vars(cls))
    body.pop("__dict__", None)
    body.pop("__weakref__", None)
    if bad == "no_predict":
        del body["predict"]
    elif bad == "update_two_args":
        body["update"] = lambda self, channel, z: None
    elif bad == "estimate_attr":
        body["estimate"] = {}
    else:
        body["measurements"] = ("heading", "sonar")
    Bad = type("Bad", (), body)
    _Counting.steps = 0
    with pytest.raises(InputError, match=match):
        wb.run(FAST, observer=Bad(), controller=_Counting(), duration=10.0, progress=False)
    assert _Counting.steps == 0
    with pytest.raises(InputError, match=match):  # the campaign refuses it up front too
        wb.campaign(FAST, observer=Bad(), runs=1, duration=10.0, executor="serial",
                    progress=False)


def test_a_wrong_controller_or_plant_is_refused_naming_method_and_protocol():
    class StepTwoArgs:
        commands = ("delta",)

        def step(self, t, estimate):
            return {"delta": 0.0}

    class DiagWithArg(_Counting):
        def diagnostics(self, t):
            return {}

    with pytest.raises(InputError, match=r"controller = StepTwoArgs object: step\(t, estimate\) "
                                         r"cannot be called as step\(t, estimate, reference\)"):
        wb.run(FAST, controller=StepTwoArgs(), duration=10.0, progress=False)
    with pytest.raises(InputError, match=r"controller = DiagWithArg object: diagnostics\(t\) "
                                         r"cannot be called as diagnostics\(\).*controller "
                                         r"protocol \(controllers.base.Controller\)"):
        wb.run(FAST, controller=DiagWithArg(), duration=10.0, progress=False)
    with pytest.raises(InputError, match=r"plant = str object.*load_ship\('kvlcc2'\)"):
        from workbench.sim.engine import build

        build(FAST, parts={"plant": "kvlcc2"})
