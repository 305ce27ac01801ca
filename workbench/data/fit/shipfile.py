"""The fitted ship written as a ship TOML with provenance (:func:`write_ship_file`).

Part of :mod:`workbench.data.fit`.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from plants.errors import InputError
from plants.parameters import ParameterSet
from workbench.data.fit.problem import FitResult


# --------------------------------------------------------------------------- output
def _opt_int(v: Any) -> int:
    """An optional count as written to TOML (0 for none: TOML has no null)."""
    return 0 if v is None else int(v)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_ship_file(
    path: str | os.PathLike[str],
    base: ParameterSet,
    result: FitResult,
    name: str | None = None,
    notes: str = "",
    command: str | None = None,
    split_rule: str | None = None,
    poorly_determined: dict[str, str] | None = None,
) -> Path:
    """Write a ship TOML file: the base set with the fitted values and the fit's provenance.

    The file loads wherever a ship name is accepted
    (:func:`plants.registry.load_ship` takes a path).

    Parameters
    ----------
    path : path
        Output file (its folder is created).
    base : ParameterSet
        The base ship's set (all fixed values, assumptions and citation).
    result : FitResult
    name : str, optional
        Ship name (default: the file stem).
    notes : str
        Free text for ``[provenance].notes``.
    command : str, optional
        The command that reproduces the file (``[fit].command``).
    split_rule : str, optional
        The rule that chose the training and validation records
        (``[fit].split_rule``).
    poorly_determined : dict, optional
        Parameter -> reason for ``[fit.poorly_determined]`` (default
        :meth:`FitResult.poorly_determined`; a file re-emitted without its
        correlations passes its own table).

    Every setting of the fit (windows, weights, noise levels, prior, bounds,
    CMA-ES population, generations and step, Gauss-Newton iterations, seed,
    sub-steps, the validation stride, the window weighting and its regime weights,
    the input clipping and its counts) is written into ``[fit]``; the parameters
    that are poorly determined are listed in ``[fit].poorly_determined``, those that
    ended on a bound
    are listed in ``[fit].on_bound`` and have no entry in
    ``[fit.standard_errors]`` (the bound, not the data, limits them, so a
    standard error would not describe them).

    Returns
    -------
    Path
    """
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"path = {path!r:.60}: expected a file path (str or Path)")
    if not isinstance(base, ParameterSet):
        hint = " (a plant: give its .params)" if hasattr(base, "params") else ""
        raise InputError(f"base = {type(base).__name__} object{hint}: expected the "
                         "ParameterSet the fit started from")
    if not isinstance(result, FitResult):
        raise InputError(f"result = {type(result).__name__} object: expected the FitResult "
                         "of workbench.fit")
    out = Path(path)
    name = name or out.stem
    values = dict(base.values)
    values.update(result.plant_parameters)
    s = result.settings
    tr, va = result.summary("train"), result.summary("validation")
    on_bound = result.at_bounds()
    prov = {
        "paper": f"identified from free-running records by the workbench's fit from the "
                 f"base set {base.name} ({base.citation})",
        "table": "[parameters]: fitted values for " + ", ".join(result.free)
                 + "; every other value as in the base set",
        "base": base.name,
        "method": f"{s['method']}: open-loop simulation error over {s['train_windows']} "
                  f"windows of {s['window_duration_s']} s; {s['cost']}",
        "train_records": ", ".join(s["train_records"]),
        "validation_records": ", ".join(s["validation_records"]),
        "cost_before": f"{result.cost_before:.6g}",
        "cost_after": f"{result.cost_after:.6g}",
        "train_final_position_error_sum_m": f"before {tr['final_position_error_sum_m_before']:.4g}"
        f", after {tr['final_position_error_sum_m_after']:.4g} over {tr['windows']} windows",
        "validation_final_position_error_sum_m":
            f"before {va['final_position_error_sum_m_before']:.4g}, after "
            f"{va['final_position_error_sum_m_after']:.4g} over {va['windows']} windows",
    }
    if notes:
        prov["notes"] = notes
    lines = [f"# {name}: identified by the workbench's fit (base {base.name}).", "[ship]",
             f"name = {_toml_value(name)}", f"model = {_toml_value(base.model)}",
             f"family = {_toml_value(base.family)}",
             "description = "
             f"{_toml_value(base.description + ', identified from free-running records')}",
             "", "[provenance]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in prov.items()]
    lines += ["", "[parameters]"]
    lines += [f"{k} = {_toml_value(float(v))}" for k, v in values.items()]
    if base.assumptions:
        lines += ["", "[assumptions]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in base.assumptions.items()]
    lines += ["", "[fit]", f"free = {_toml_value(result.free)}",
              f"method = {_toml_value(s['method'])}",
              f"window_duration_s = {_toml_value(float(s['window_duration_s']))}",
              f"window_stride_s = {_toml_value(float(s['window_stride_s']))}",
              f"prior = {_toml_value(float(s['prior']))}",
              f"seed = {_toml_value(int(s['seed']))}",
              f"max_windows_per_record = {_toml_value(_opt_int(s['max_windows_per_record']))}",
              "validation_window_stride_s = "
              f"{_toml_value(float(s.get('validation_window_stride_s', s['window_duration_s'])))}",
              f"window_weighting = {_toml_value(s.get('window_weighting', 'equal'))}",
              f"train_window_count = {_toml_value(int(s['train_windows']))}",
              f"validation_window_count = {_toml_value(int(s['validation_windows']))}",
              f"spread = {_toml_value(float(s['spread']))}",
              f"popsize = {_toml_value(int(s['popsize']))}",
              f"generations = {_toml_value(int(s['generations']))}",
              f"sigma0 = {_toml_value(float(s['sigma0']))}",
              f"gauss_newton_iterations = {_toml_value(int(s['gauss_newton_iterations']))}",
              f"substeps = {_toml_value(int(s['substeps']))}",
              f"on_bound = {_toml_value(on_bound)}",
              f"cost_before = {_toml_value(result.cost_before)}",
              f"cost_after = {_toml_value(result.cost_after)}",
              f"train_records = {_toml_value(s['train_records'])}",
              f"validation_records = {_toml_value(s['validation_records'])}"]
    if command:
        lines.append(f"command = {_toml_value(command)}")
    if split_rule:
        lines.append(f"split_rule = {_toml_value(split_rule)}")
    if "clipped_samples" in s:
        lines += [f"input_policy = {_toml_value(s['input_policy'])}",
                  f"clipped_train_samples = {_toml_value(int(s['clipped_samples']['train']))}",
                  "clipped_validation_samples = "
                  f"{_toml_value(int(s['clipped_samples']['validation']))}"]
    pd = result.poorly_determined() if poorly_determined is None else dict(poorly_determined)
    if pd:
        lines += ["", "[fit.poorly_determined]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in pd.items()]
    if s.get("regime_weights"):
        lines += ["", "[fit.regime_weights]"]
        lines += [f"{k} = {_toml_value(float(v))}" for k, v in s["regime_weights"].items()]
    lines += ["", "[fit.weights]"]
    lines += [f"{k} = {_toml_value(float(v))}" for k, v in dict(s["weights"]).items()]
    lines += ["", "[fit.noise_sigma]"]
    lines += [f"{k} = {_toml_value(float(v))}" for k, v in dict(s["noise_sigma"]).items()]
    lines += ["", "[fit.base_values]"]
    lines += [f"{n} = {_toml_value(float(v))}" for n, v in zip(result.free, result.base,
                                                              strict=True)]
    lines += ["", "[fit.standard_errors]"]
    lines += [f"{n} = {_toml_value(float(v))}" for n, v in zip(result.free,
                                                              result.standard_errors,
                                                              strict=True)
              if n not in on_bound]
    lines += ["", "[fit.bounds]"]
    lines += [f"{n} = {_toml_value([float(a), float(b)])}"
              for n, a, b in zip(result.free, result.lower, result.upper, strict=True)]
    for split in ("train", "validation"):
        for r in getattr(result, split):
            lines += ["", f"[[fit.{split}_windows]]", f"record = {_toml_value(r['record'])}",
                      f"start_s = {_toml_value(float(r['start_s']))}",
                      f"duration_s = {_toml_value(float(r['duration_s']))}",
                      f"clipped_samples = {_toml_value(int(r.get('clipped_samples', 0)))}",
                      "final_position_error_m = "
                      f"{_toml_value(float(r['final_position_error_m']))}",
                      "final_position_error_m_base = "
                      f"{_toml_value(float(r['before']['final_position_error_m']))}",
                      f"heading_error_rms_deg = {_toml_value(float(r['heading_error_rms_deg']))}",
                      "heading_error_rms_deg_base = "
                      f"{_toml_value(float(r['before']['heading_error_rms_deg']))}"]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    os.replace(tmp, out)
    return out
