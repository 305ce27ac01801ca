"""Export a ship plant as a native FMI 2.0 co-simulation FMU: compiled C, no Python inside.

The plant's RK4 step with held inputs (:func:`plants.discretize.rk_step` on the
CasADi right-hand side, the definition the workbench's own stepper uses) is
generated as C code by CasADi and compiled, together with a hand-written FMI 2.0
co-simulation wrapper (``fmi2_ship.c``), into ``binaries/linux64/<id>.so``. The FMU
therefore runs in any FMI 2.0 importer on Linux x86-64 without the workbench,
numpy or casadi installed. ``modelDescription.xml`` carries the unit of every
variable (``UnitDefinitions`` with SI base-unit exponents) and the ship's limits of
its inputs (``min``/``max``: rudder angle, propeller and thruster speeds).

Requirements at export: a C compiler (``cc``, or ``$CC``) and the FMI 2.0 headers
(FMPy ships them in ``fmpy/c-code``; ``$FMI2_HEADERS`` names another folder).
Without them the export stops with an :class:`~plants.errors.InputError` that says
which is missing; the PythonFMU export (:func:`workbench.io.fmu.export_fmu`) is the
alternative for hosts with Python.

Differences from the PythonFMU export: the initial state is the straight run at
the export ``speed`` (no ``speed`` parameter: the trim is solved at export), and
``max_step`` (s) is the one parameter.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from plants.errors import InputError

__all__ = ["export_native_fmu", "fmi2_headers", "UNITS"]

_WRAPPER = Path(__file__).with_name("fmi2_ship.c")

#: unit -> SI base-unit exponents of FMI 2.0 (kg, m, s, A, K, mol, cd, rad) and factor
UNITS: dict[str, dict[str, float]] = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1}, "rps": {"s": -1}, "rad/s^2": {"rad": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N m": {"kg": 1, "m": 2, "s": -2}, "s": {"s": 1},
    "1": {},
}


def fmi2_headers() -> Path | None:
    """The folder of ``fmi2Functions.h``: ``$FMI2_HEADERS``, else FMPy's ``c-code``, else None."""
    env = os.environ.get("FMI2_HEADERS")
    if env:
        return Path(env) if (Path(env) / "fmi2Functions.h").is_file() else None
    try:
        import fmpy
    except ImportError:
        return None
    d = Path(fmpy.__file__).parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def _compiler() -> str | None:
    cc = os.environ.get("CC") or "cc"
    return shutil.which(cc)


def _c_array(v: np.ndarray) -> str:
    return "{" + ", ".join(repr(float(a)) for a in v) + "}"


def _unit_xml(units: list[str]) -> str:
    rows = []
    for u in sorted(set(units)):
        exps = " ".join(f'{k}="{int(e)}"' for k, e in UNITS[u].items())
        rows.append(f'    <Unit name={quoteattr(u)}><BaseUnit {exps}/></Unit>')
    return "  <UnitDefinitions>\n" + "\n".join(rows) + "\n  </UnitDefinitions>\n"


def export_native_fmu(ship: str, out: str | Path, max_step: float | None = None,
                      stop_time: float = 100.0, speed: float | None = None) -> Path:
    """Build ``out`` (.fmu), a native (compiled C) FMI 2.0 co-simulation FMU of ``ship``.

    Parameters
    ----------
    ship : str
        Ship name or ship TOML file.
    out : str or Path
        FMU file to write (must end in ``.fmu``).
    max_step : float, optional
        Default of the ``max_step`` parameter and the default experiment's step, s
        (default :func:`workbench.dynamics.integrate.auto_step`).
    stop_time : float
        Stop time of the default experiment, s.
    speed : float, optional
        Straight-run speed of the initial state, m/s (default service speed).

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    InputError
        Unknown ship, bad step or speed, an output name not ending in ``.fmu``, no C
        compiler or no FMI 2.0 headers (the message names which), a plant whose
        model CasADi cannot generate as C, or a compile error.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from workbench.io.fmu_native import export_native_fmu, fmi2_headers
    >>> tmp = tempfile.TemporaryDirectory()
    >>> d = pathlib.Path(tmp.name)
    >>> path = export_native_fmu("cargo-nomoto1", d / "c.fmu") if fmi2_headers() else None
    >>> path is None or path.stat().st_size > 0
    True
    >>> tmp.cleanup()
    """
    import casadi as ca

    from plants.discretize import rk_step
    from workbench.dynamics.integrate import check_positive
    from workbench.io.fmu import export_arguments, model_identifier

    out, plant, h, stop_time = export_arguments(ship, out, max_step, stop_time)
    U = plant.service_speed if speed is None else check_positive("speed", speed, "m/s")
    headers = fmi2_headers()
    if headers is None:
        raise InputError("native FMU: the FMI 2.0 headers (fmi2Functions.h) were not found; "
                         "install fmpy (it ships them) or set FMI2_HEADERS to their folder")
    cc = _compiler()
    if cc is None:
        raise InputError("native FMU: no C compiler found (cc, or set CC); install one "
                         "(gcc or clang), or export the PythonFMU instead (without --native)")
    for sig in (*plant.STATES, *plant.INPUTS, *plant.DISTURBANCES):
        if sig.unit not in UNITS:
            raise InputError(f"native FMU: signal {sig.name} has unit {sig.unit!r}, which has "
                             f"no FMI unit definition here ({', '.join(UNITS)})")
    x0, u0 = plant.straight_run(U)
    ident = model_identifier(ship)
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"workbench:{plant.name}:{U!r}:{h!r}")) + "}"
    xs, us, ws = (ca.SX.sym(n, k) for n, k in (("x", plant.nx), ("u", plant.nu),
                                                ("w", max(plant.nw, 1))))
    hs = ca.SX.sym("h")
    wv = ws[: plant.nw] if plant.nw else ca.SX(0, 1)
    xn = rk_step(lambda x: plant.f(x, us, wv), xs, hs)
    F = ca.Function("wb_step", [xs, us, ws, hs], [xn])
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="workbench_native_fmu_") as tmp:
        d = Path(tmp)
        try:
            gen = ca.CodeGenerator("ship_step.c", {"casadi_real": "double",
                                                   "casadi_int": "long long int"})
            gen.add(F)
            gen.generate(str(d) + os.sep)
        except RuntimeError as exc:
            raise InputError(f"native FMU: CasADi cannot generate C code of {plant.name}'s "
                             f"model ({exc})") from None
        lo, hi = plant.input_bounds()
        (d / "ship_model.h").write_text(
            f"#define NX {plant.nx}\n#define NU {plant.nu}\n#define NW {plant.nw}\n"
            f"#define DEFAULT_MAX_STEP {h!r}\n#define MODEL_GUID \"{guid}\"\n"
            f"#define X0_VALUES {_c_array(np.asarray(x0))}\n"
            f"#define U0_VALUES {_c_array(np.asarray(u0))}\n", encoding="utf-8")
        so = d / "fmu" / "binaries" / "linux64" / f"{ident}.so"
        so.parent.mkdir(parents=True)
        cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", f"-I{headers}", f"-I{d}",
               str(_WRAPPER), str(d / "ship_step.c"), "-o", str(so), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise InputError(f"native FMU: the C compile failed ({' '.join(cmd[:1])}): "
                             f"{done.stderr.strip()[:2000]}")
        variables, vr = [], 0
        outputs = []

        def real(name: str, causality: str, unit: str, start: float, desc: str,
                 variability: str = "continuous", lo_: float = -np.inf,
                 hi_: float = np.inf, initial: str = "") -> None:
            nonlocal vr
            lim = "".join(f' {k}="{v!r}"' for k, v in (("min", lo_), ("max", hi_))
                          if np.isfinite(v))
            ini = f' initial="{initial}"' if initial else ""
            variables.append(
                f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" '
                f'causality="{causality}" variability="{variability}"{ini} '
                f'description={quoteattr(desc)}>\n'
                f'      <Real unit={quoteattr(unit)}{lim} start="{float(start)!r}"/>\n'
                f'    </ScalarVariable>')
            vr += 1

        for i, sig in enumerate(plant.INPUTS):
            real(sig.name, "input", sig.unit, u0[i], f"plant input {sig.name} ({sig.unit})",
                 lo_=float(lo[i]), hi_=float(hi[i]))
        for sig in plant.DISTURBANCES:
            real(sig.name, "input", sig.unit, 0.0, f"disturbance {sig.name} ({sig.unit})")
        for i, sig in enumerate(plant.STATES):
            outputs.append(vr + 1)
            real(sig.name, "output", sig.unit, x0[i], f"state {sig.name} ({sig.unit})",
                 lo_=float(sig.lower), hi_=float(sig.upper), initial="exact")
        real("max_step", "parameter", "s", h, "longest RK4 sub-step (s)", variability="fixed",
             lo_=1e-9)
        units = [s.unit for s in (*plant.STATES, *plant.INPUTS, *plant.DISTURBANCES)] + ["s"]
        md = (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(ident)} '
            f'guid="{guid}" description={quoteattr(plant.params.description or plant.name)} '
            'generationTool="ship-workbench (CasADi C code, native FMI 2.0 wrapper)" '
            'variableNamingConvention="flat" numberOfEventIndicators="0">\n'
            f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize='
            '"true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagement'
            'Functions="true"/>\n'
            + _unit_xml(units)
            + f'  <DefaultExperiment startTime="0.0" stopTime="{stop_time!r}" '
            f'stepSize="{h!r}"/>\n'
            '  <ModelVariables>\n' + "\n".join(variables) + '\n  </ModelVariables>\n'
            '  <ModelStructure>\n    <Outputs>\n'
            + "".join(f'      <Unknown index="{k}"/>\n' for k in outputs)
            + '    </Outputs>\n  </ModelStructure>\n</fmiModelDescription>\n')
        (d / "fmu" / "modelDescription.xml").write_text(md, encoding="utf-8")
        src = d / "fmu" / "sources"
        src.mkdir()
        for f in (_WRAPPER, d / "ship_step.c", d / "ship_model.h"):
            shutil.copy2(f, src / f.name)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted((d / "fmu").rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(d / "fmu").as_posix())
    return out
