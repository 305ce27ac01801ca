"""The Python slave of an exported ship FMU (FMI 2.0 co-simulation, built with PythonFMU).

:func:`workbench.io.fmu.export_fmu` copies this file into the FMU with the class
renamed after the ship (the FMU's model identifier) and a ``ship.json`` next to it
naming the ship file (also packed) and the defaults. The slave loads the ship
with :func:`plants.registry.load_ship` and integrates it with the workbench's
compiled fixed-step RK4 (:class:`workbench.sim.integrate.Stepper`), inputs and
disturbances held over each communication step, split into equal sub-steps no
longer than the parameter ``max_step``. So one communication step of
``max_step`` s is exactly one step of ``workbench maneuver`` / ``workbench run``.

Variables (SI units; names as the plant's):

- inputs: the plant's inputs (``delta`` rad, ``n`` rev/s, thruster speeds ...)
  and disturbances (``wind_speed`` m/s, ``wind_dir`` rad from, ``current_speed``
  m/s, ``current_dir`` rad towards), where the plant has them; start values = the
  straight run at the service speed (rudder and propeller), zero disturbances;
- outputs: the plant's states (``x``, ``y``, ``psi``, ``u``, ``v``, ``r`` ...);
- parameters: ``speed`` (initial straight-run speed, m/s) and ``max_step`` (s).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np
from pythonfmu import (
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Real,
)

from plants.registry import load_ship
from workbench.sim.integrate import Stepper


class WorkbenchShip(Fmi2Slave):
    """A workbench plant as an FMI 2.0 co-simulation slave."""

    author = "ship-workbench"
    description = "Ship plant of the ship control-design workbench (held-input RK4)"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        with open(os.path.join(self.resources, "ship.json"), encoding="utf-8") as fh:
            meta = json.load(fh)
        self.plant = load_ship(os.path.join(self.resources, meta["ship_file"]))
        p = self.plant
        self.description = f"{meta['ship']}: {p.params.family} plant of the ship workbench"
        self.speed = float(meta["speed"])
        self.max_step = float(meta["max_step"])
        self.default_experiment = DefaultExperiment(0.0, float(meta["stop_time"]),
                                                    self.max_step)
        x0, u0 = p.straight_run(self.speed)
        self.x = np.array(x0, dtype=float)
        self.u = np.array(u0, dtype=float)
        self.w = np.zeros(p.nw)
        self.stepper: Stepper | None = None
        for i, s in enumerate(p.INPUTS):
            self.register_variable(Real(
                s.name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=f"{s.description}, {s.unit}", getter=self._get(self.u, i),
                setter=self._set(self.u, i)))
        for i, s in enumerate(p.DISTURBANCES):
            self.register_variable(Real(
                s.name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                description=f"{s.description}, {s.unit}", getter=self._get(self.w, i),
                setter=self._set(self.w, i)))
        for i, s in enumerate(p.STATES):
            self.register_variable(Real(
                s.name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.exact, description=f"{s.description}, {s.unit}",
                getter=self._get(self.x, i)))
        self.register_variable(Real(
            "speed", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            initial=Fmi2Initial.exact, description="initial straight-run speed, m/s"))
        self.register_variable(Real(
            "max_step", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            initial=Fmi2Initial.exact, description="longest RK4 sub-step, s"))

    @staticmethod
    def _get(arr: np.ndarray, i: int) -> Any:
        return lambda: float(arr[i])

    @staticmethod
    def _set(arr: np.ndarray, i: int) -> Any:
        def setter(value: float) -> None:
            arr[i] = value
        return setter

    def exit_initialization_mode(self) -> None:
        """Start from the straight run at ``speed``; compile the step."""
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed = {self.speed!r} m/s: expected a finite number > 0")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"max_step = {self.max_step!r} s: expected a finite number > 0")
        x0, _ = self.plant.straight_run(self.speed)
        self.x[:] = x0
        self.stepper = Stepper(self.plant)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Integrate over ``[current_time, current_time + step_size]`` with held inputs."""
        if self.stepper is None:
            return False
        n = max(1, math.ceil(step_size / self.max_step - 1e-9))
        h = step_size / n
        for _ in range(n):
            self.x[:] = self.stepper.step(self.x, self.u, self.w, h)
        return bool(np.all(np.isfinite(self.x)))
