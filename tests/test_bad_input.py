"""Table-driven bad-input checks: every error names the
argument or field, the value and what was expected."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from plants.errors import InputError, ParameterError, UnknownShipError
from plants.registry import DATA_DIR, available_ships, load_ship
from workbench.design.maneuvers import turning_circle, zigzag

BASE = (DATA_DIR / "cargo-nomoto2.toml").read_text()


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    assert old in BASE, old
    p = tmp_path / "ship.toml"
    p.write_text(BASE.replace(old, new, 1))
    return p


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("L = 161.0\n", "", r"ship\.toml: parameters\.L is missing; expected a finite number > 0 in m"),
        ("L = 161.0", 'L = "long"', r"parameters\.L = 'long' is not numeric"),
        ("L = 161.0", "L = nan", r"parameters\.L = nan is not finite"),
        ("L = 161.0", "L = inf", r"parameters\.L = inf is not finite"),
        ("L = 161.0", "L = 0.0", r"parameters\.L = 0\.0 is physically impossible; expected a finite number > 0 in m"),
        ("U0 = 7.7", "U0 = -7.7", r"parameters\.U0 = -7\.7 is physically impossible"),
        ("K_prime = 3.86", "K_prime = 0.0", r"parameters\.K_prime = 0\.0 is physically impossible; expected a finite non-zero"),
        ("delta_max = 0.6108652381980153", "delta_max = -0.6", r"parameters\.delta_max = -0\.6"),
        ("T3_prime = 0.89", "T3_prime = 0.89\nmass = 5.0", r"unknown parameter\(s\) mass"),
        ("[provenance]", "[prov]", r"provenance\.paper is missing"),
        ('model = "nomoto2"', 'model = "warp-drive"', r"plant model 'warp-drive' is unknown; known models: "),
        ("[parameters]", "[parameters\n", r"not valid TOML"),
    ],
)
def test_parameter_file_errors_name_file_field_and_value(tmp_path, old, new, pattern):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ParameterError, match=pattern):
        load_ship(path)


def test_unknown_ship_lists_the_available_ones():
    with pytest.raises(UnknownShipError, match=r"ship 'titanic' is unknown; available ships: ") as e:
        load_ship("titanic")
    for name in available_ships():
        assert name in str(e.value)


@pytest.mark.parametrize(
    "call, pattern",
    [
        (lambda p: turning_circle(p, math.radians(40.0)),
         r"rudder = 40 deg is beyond the rudder limit of cargo-nomoto2 \(\|delta\| <= 35 deg\)"),
        (lambda p: turning_circle(p, math.radians(-36.0)), r"rudder = -36 deg is beyond"),
        (lambda p: turning_circle(p, 0.0), r"rudder = 0 deg: a turning circle needs"),
        (lambda p: turning_circle(p, math.radians(20.0), h=0.0), r"step h = 0\.0 s"),
        (lambda p: turning_circle(p, math.radians(20.0), speed=-1.0), r"speed = -1\.0 m/s"),
        (lambda p: zigzag(p, math.radians(50.0)), r"angle = 50 deg is beyond the rudder limit"),
        (lambda p: zigzag(p, -0.1), r"angle = -5\.72958 deg: expected a positive rudder angle"),
        (lambda p: turning_circle(p, math.radians(20.0), speed=3.0),
         r"speed = 3\.0 m/s: the Nomoto model cargo-nomoto2 is identified at U0 = 7\.7 m/s only"),
    ],
)
def test_manoeuvre_input_errors(call, pattern):
    plant = load_ship("cargo-nomoto2")
    with pytest.raises(InputError, match=pattern):
        call(plant)


def test_disturbance_a_plant_does_not_model_is_an_error():
    plant = load_ship("cargo-nomoto2")
    with pytest.raises(ValueError, match=re.escape(
            "plant cargo-nomoto2 (nomoto2) does not model disturbance 'wind_speed'; it models: none")):
        plant.disturbance_vector(wind_speed=5.0)


def test_rhs_rejects_wrong_shapes():
    plant = load_ship("cargo-nomoto2")
    with pytest.raises(TypeError, match=r"u must be a 1-D array of length 1; got shape \(2,\)"):
        plant.rhs(np.zeros(5), np.zeros(2))
