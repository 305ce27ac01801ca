"""Scenario factory of the ``nmpc-berthing`` controller (``CONTROLLERS`` registry).

It picks the embedded model the controller carries, by ``[controller] embedded``:

- ``"reduced"`` (default): :func:`workbench.design.reduction.fit_berthing_model`
  fitted with the forecast mean wind of ``[environment.wind]``;
- ``"reduced-calm"``: the same fit without wind;
- ``"plant-wind"`` / ``"plant-calm"``: the full plant itself
  (:meth:`plants.embedded.EmbeddedModel.from_plant`) with / without that wind;

and builds the controller with
:func:`controllers.nmpc.factory.berthing_nmpc_from_scenario`.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from controllers.nmpc import BerthingNMPC
from controllers.nmpc.factory import berthing_nmpc_from_scenario, forecast_disturbance
from plants.core import plant_key
from plants.embedded import EmbeddedModel
from plants.lru import BoundedCache

__all__ = ["make_berthing_nmpc", "berthing_embedded_model"]

#: reduced models kept per process (:func:`berthing_embedded_model`): every run of a
#: berthing scenario fits the same model, and a campaign or a test session makes many
#: runs in one process. Keyed by the plant's content (:func:`plants.core.plant_key`),
#: the wind of the fit and the native thread pools in effect (the least-squares fit
#: sums in an order that depends on the BLAS thread count: a fit made outside a run's
#: pinned pools is not the fit of a run).
_FITS: BoundedCache[EmbeddedModel] = BoundedCache(8)


def _reduced(plant: Any, w: Any) -> EmbeddedModel:
    """:func:`workbench.design.reduction.fit_berthing_model` of ``plant`` and ``w``, kept
    per process (:data:`_FITS`); each call gets its own ``info``."""
    from workbench.design.reduction import fit_berthing_model
    from workbench.sim.threads import pool_threads

    key = plant_key(plant)
    if key is None:
        return fit_berthing_model(plant, w)
    key = (key, b"" if w is None else np.asarray(w, dtype=float).tobytes(), pool_threads())
    kept = _FITS.get(key)
    if kept is None:
        kept = fit_berthing_model(plant, w)
        _FITS.put(key, kept)
    return EmbeddedModel(kept.name, kept.f, list(kept.state_names), plant.input_names,
                         copy.deepcopy(kept.info))


def berthing_embedded_model(plant: Any, section: Mapping[str, Any],
                            scenario: Any) -> EmbeddedModel:
    """The embedded model named by ``section["embedded"]`` (module docstring).

    Parameters
    ----------
    plant : Plant
    section : mapping
        ``[controller]`` table.
    scenario : Scenario
        For the forecast wind.
    """
    w = forecast_disturbance(plant, section, scenario.data)
    if str(section.get("embedded", "reduced")).startswith("reduced"):
        return _reduced(plant, w)
    return EmbeddedModel.from_plant(plant, w)


def make_berthing_nmpc(plant: Any, section: Mapping[str, Any], scenario: Any) -> BerthingNMPC:
    """Factory of the ``nmpc-berthing`` controller.

    Parameters
    ----------
    plant : Plant
        The simulated plant (the embedded model is derived from it).
    section : mapping
        ``[controller]`` table (keys: see
        :func:`controllers.nmpc.factory.berthing_nmpc_from_scenario`).
    scenario : Scenario

    Returns
    -------
    BerthingNMPC
    """
    model = berthing_embedded_model(plant, section, scenario)
    return berthing_nmpc_from_scenario(plant, section, scenario, model)
