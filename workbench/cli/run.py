"""``workbench run NAME|FILE``: one closed-loop scenario run.

JSON (``--json``): ``scenario``, ``seed``, ``plant_model``, ``duration_s``,
``wall_s``, ``real_time_factor``, ``metrics`` (finite numbers and booleans), plus
``undefined_metrics`` (names of metrics undefined for this run), ``status``
(ok | diverged | error), ``message``, ``setup_s``, ``files``.
A diverged or failed run exits with status 1 (its partial results are saved
when ``--out`` is given).

``--set KEY=VALUE`` (repeatable) sets a dotted scenario key before the run
(:meth:`workbench.sim.scenario.Scenario.with_overrides`), in the units of the
scenario file: ``--set colav.safety_distance=1200 --set colav.type=vo``. Values
are parsed as ``campaign --vary`` items (int, float, ``true``/``false``, else a
string); a value with commas is a list (``--set colav.speed_factors=0.5,1``); a value
in brackets is a TOML array, nested lists included
(``--set "reference.heading=[[0, 20], [300, -10]]"``).
"""

from __future__ import annotations

import argparse

from workbench.cli.common import add_json_flag, add_progress_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``run``."""
    p.add_argument("scenario", help="built-in scenario name (workbench scenarios) or TOML path")
    p.add_argument("--seed", type=int, default=None, help="seed (default: [scenario].seed)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="set a dotted scenario key (file units, degrees for angles); "
                   "repeatable; a,b,c is a list; [[0, 20], [300, -10]] a TOML array")
    p.add_argument("--out", default=None, help="write log.npz, result.json, scenario copy here")
    p.add_argument("--plot", action="store_true", help="also write track.png, histories.png "
                   "(needs --out)")
    add_progress_flag(p)
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the scenario and print the summary."""
    from plants.errors import InputError
    from workbench.sim.engine import run as engine_run

    if args.plot and not args.out:
        raise InputError("--plot needs --out DIR (where to write the plots)")
    progress = args.progress if args.progress is not None else (False if args.json else None)
    scenario = args.scenario
    if args.overrides:
        from workbench.sim.scenario import load_scenario

        scenario = load_scenario(scenario).with_overrides(parse_overrides(args.overrides))
    res = engine_run(scenario, seed=args.seed, out=args.out, plot=args.plot,
                     progress=progress)
    doc = res.summary()
    if args.json:
        emit_json(doc)
    else:
        print(f"{res.scenario} (seed {res.seed}, {res.plant_model}): {res.status}; "
              f"{res.duration_s:.1f} s simulated in {res.wall_s:.3f} s "
              f"({res.real_time_factor:.0f}x real time)")
        if res.message:
            print(res.message)
        print_table([[k, v] for k, v in res.metrics.items()], ["metric", "value"])
        for f in res.files:
            print(f"wrote {f}")
    return 0 if res.status == "ok" else 1


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``KEY=VALUE`` texts as a dict of dotted keys (module docstring for the values).

    Raises
    ------
    InputError
        No ``=``, an empty key or part, an empty value or list item, a key given twice.

    Examples
    --------
    >>> parse_overrides(["colav.safety_distance=1200", "colav.speed_factors=0.5,1"])
    {'colav.safety_distance': 1200, 'colav.speed_factors': [0.5, 1]}
    >>> parse_overrides(["reference.heading=[[0, 20], [300, -10.5]]"])
    {'reference.heading': [[0, 20], [300, -10.5]]}
    """
    import tomllib

    from plants.errors import InputError
    from workbench.campaign.runner import parse_value
    from workbench.campaign.variants import parse_list, split_assignment

    out: dict[str, object] = {}
    for text in items:
        key, value = split_assignment(text, "--set",
                                      "KEY=VALUE, e.g. colav.safety_distance=1200")
        if not value:
            raise InputError(f"--set {text!r}: expected a value after '='")
        if key in out:
            raise InputError(f"--set {key}: given twice")
        if value.startswith("["):
            try:
                out[key] = tomllib.loads(f"v = {value}")["v"]
            except tomllib.TOMLDecodeError as exc:
                raise InputError(f"--set {text!r}: {value!r} is not a TOML array ({exc}); "
                                 "expected e.g. [[0, 20], [300, -10]]") from None
        elif "," in value:
            out[key] = parse_list(value, f"--set {text!r}")
        else:
            out[key] = parse_value(value)
    return out
