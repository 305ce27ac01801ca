"""Parameter sets: data files with provenance, validated on load.

A ship is one TOML file in ``plants/data/``::

    [ship]
    name = "kvlcc2"            # the name users type
    model = "mmg-standard"     # key of the plant class in plants.registry
    family = "mmg"             # family word: nomoto, fossen, mmg, abkowitz
    description = "..."

    [provenance]               # where the numbers come from
    paper = "Yasukawa & Yoshimura (2015), J. Mar. Sci. Technol. 20:37-52"
    table = "Tables 1-3"
    page = "pp. 40-44"

    [parameters]               # SI units, rad; names fixed by the plant class
    L = 320.0

    [assumptions]              # optional: values not published, and why
    R0 = "full-scale resistance from ..."

The plant class declares a :class:`ParamSpec` for each parameter it reads; the
loader checks presence, type, finiteness and physical range and raises a
:class:`~plants.errors.ParameterError` naming file, field and value.
"""

from __future__ import annotations

import copy
import hashlib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from plants.errors import ParameterError
from plants.lru import BoundedCache

__all__ = ["ParamSpec", "ParameterSet", "load_parameter_file", "validate_parameters", "read_toml"]

Check = Literal["any", "positive", "nonnegative", "negative", "nonpositive", "fraction", "nonzero"]

_CHECK_TEXT = {
    "any": "a finite number",
    "positive": "a finite number > 0",
    "nonnegative": "a finite number >= 0",
    "negative": "a finite number < 0",
    "nonpositive": "a finite number <= 0",
    "fraction": "a finite number in [0, 1]",
    "nonzero": "a finite non-zero number",
}


@dataclass(frozen=True)
class ParamSpec:
    """What a plant expects of one parameter.

    Parameters
    ----------
    unit : str
        SI unit, or ``"-"`` for non-dimensional values.
    description : str
        One line: what the parameter is, with its symbol in the source.
    check : str
        Physical range: ``any``, ``positive``, ``nonnegative``, ``negative``,
        ``nonpositive``, ``fraction`` (in [0, 1]) or ``nonzero``.
    default : float or None
        Value used when the file omits it; ``None`` makes it required.
    """

    unit: str
    description: str
    check: Check = "any"
    default: float | None = None

    def admits(self, value: float) -> bool:
        """Whether ``value`` satisfies the range check (finite assumed)."""
        return {
            "any": True,
            "positive": value > 0.0,
            "nonnegative": value >= 0.0,
            "negative": value < 0.0,
            "nonpositive": value <= 0.0,
            "fraction": 0.0 <= value <= 1.0,
            "nonzero": value != 0.0,
        }[self.check]

    @property
    def expected(self) -> str:
        """Human-readable description of the admissible values."""
        return f"{_CHECK_TEXT[self.check]} in {self.unit}"


@dataclass(frozen=True)
class ParameterSet:
    """A validated parameter set of one ship.

    Attributes
    ----------
    name : str
        Ship name (``[ship].name``).
    model : str
        Plant-class key (``[ship].model``).
    family : str
        Model family word (``nomoto``, ``fossen``, ``mmg``, ``abkowitz``).
    values : dict of str to float
        Parameter values in SI units.
    provenance : dict of str to str
        Paper, table, page and notes.
    description : str
        One-line description of the ship and model.
    assumptions : dict of str to str
        Parameters whose values are not published, with the reason chosen.
    source_file : str
        The file it came from ("<memory>" for sets built in code).
    """

    name: str
    model: str
    family: str
    values: Mapping[str, float]
    provenance: Mapping[str, str] = field(default_factory=dict)
    description: str = ""
    assumptions: Mapping[str, str] = field(default_factory=dict)
    source_file: str = "<memory>"

    def __getitem__(self, key: str) -> float:
        try:
            return self.values[key]
        except KeyError:
            raise ParameterError(
                f"{self.source_file}: parameter {key!r} is not in the set of ship "
                f"{self.name!r} (has: {', '.join(sorted(self.values))})"
            ) from None

    def replace(self, **changes: float) -> ParameterSet:
        """Copy with some values changed (for studies); no validation here."""
        values = dict(self.values)
        values.update({k: float(v) for k, v in changes.items()})
        return ParameterSet(
            self.name, self.model, self.family, values, self.provenance,
            self.description, self.assumptions, self.source_file,
        )

    @property
    def citation(self) -> str:
        """Short citation string: paper, table, page."""
        parts = [self.provenance.get(k, "") for k in ("paper", "table", "page")]
        return ", ".join(p for p in parts if p)


def _as_float(source: str, key: str, raw: Any, spec: ParamSpec) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise ParameterError(
            f"{source}: parameters.{key} = {raw!r} is not numeric; expected {spec.expected}"
        )
    value = float(raw)
    if not math.isfinite(value):
        raise ParameterError(
            f"{source}: parameters.{key} = {raw!r} is not finite; expected {spec.expected}"
        )
    if not spec.admits(value):
        raise ParameterError(
            f"{source}: parameters.{key} = {value!r} is physically impossible; "
            f"expected {spec.expected} ({spec.description})"
        )
    return value


def validate_parameters(
    raw: Mapping[str, Any], specs: Mapping[str, ParamSpec], source: str = "<memory>"
) -> dict[str, float]:
    """Check raw values against the specs and return clean floats.

    Parameters
    ----------
    raw : mapping
        Parameter name to raw value (as read from TOML).
    specs : mapping
        Parameter name to :class:`ParamSpec`.
    source : str
        File name used in error messages.

    Returns
    -------
    dict of str to float

    Raises
    ------
    ParameterError
        Missing, non-numeric, non-finite or out-of-range value, or an unknown key.
    """
    unknown = sorted(set(raw) - set(specs))
    if unknown:
        raise ParameterError(
            f"{source}: unknown parameter(s) {', '.join(unknown)}; "
            f"this model reads: {', '.join(sorted(specs))}"
        )
    out: dict[str, float] = {}
    for key, spec in specs.items():
        if key not in raw:
            if spec.default is None:
                raise ParameterError(
                    f"{source}: parameters.{key} is missing; expected {spec.expected} "
                    f"({spec.description})"
                )
            out[key] = float(spec.default)
            continue
        out[key] = _as_float(source, key, raw[key], spec)
    from plants.bounds import check_bounds

    check_bounds(out, {k: s.unit for k, s in specs.items()}, source)
    return out


#: Parsed TOML documents kept per process (least recently used dropped beyond this).
TOML_CACHE_SIZE = 64

#: SHA-256 of a file's bytes -> its parsed document. Keyed by content, so an edited
#: file (new bytes) is parsed again; :func:`read_toml` returns a deep copy, so a
#: caller that changes its document cannot change the next read.
_TOML_CACHE: BoundedCache[dict[str, Any]] = BoundedCache(TOML_CACHE_SIZE)


def read_toml(path: str | Path, what: str,
              error: type[Exception] = ParameterError) -> dict[str, Any]:
    """The TOML document in ``path``, or ``error`` naming the file and what is wrong.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file should be, for the message (``"a TOML scenario"``).
    error : exception class
        Raised for a file that cannot be read, is not UTF-8 or is not TOML.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> tmp = tempfile.TemporaryDirectory()
    >>> f = pathlib.Path(tmp.name) / "x.toml"
    >>> _ = f.write_bytes(b"a = [")
    >>> try:
    ...     read_toml(f, "a TOML file")
    ... except ParameterError as exc:
    ...     print("not valid TOML" in str(exc))
    True
    >>> tmp.cleanup()
    """
    p = Path(path)
    try:
        data = p.read_bytes()
        key = hashlib.sha256(data).digest()
        doc = _TOML_CACHE.get(key)
        if doc is None:
            doc = tomllib.loads(data.decode("utf-8"))
            _TOML_CACHE.put(key, doc)
        return copy.deepcopy(doc)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason}); "
                    f"expected {what}") from None
    except OSError as exc:
        raise error(f"{p}: cannot be read ({exc.strerror or exc})") from None


#: The characters of a name that becomes a file name (ships, scenarios, campaigns).
NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")


def check_ship_name(name: Any, key: str = "ship.name",
                    error: type[Exception] = ParameterError) -> str:
    """``name`` if it is a safe ship name: letters, digits, ``.``, ``_``, ``-`` (as scenarios).

    Ship names become file names (plots, FMU identifiers, fitted sets) and are
    printed in reports; a ``/``, a leading ``.`` or markup could lead outside an
    output folder or into a page. Scenario and campaign names follow the same
    rule (the scenario check passes ``error=InputError``).

    Parameters
    ----------
    name : any
        The name to check.
    key : str
        The field or argument the message names (``"ship.name"``, ``"--name"``).
    error : exception class
        Raised for a bad name.

    Raises
    ------
    ParameterError
        (or ``error``) Not a string, empty, longer than 128 characters, a leading
        ``.``, or another character.

    >>> check_ship_name("esso-osaka-3m-si")
    'esso-osaka-3m-si'
    """
    if not isinstance(name, str) or not name:
        raise error(f"{key} = {name!r}: expected a non-empty name of letters, digits, "
                    "'.', '_', '-'")
    bad = sorted(set(name) - NAME_CHARS)
    if bad or name.startswith(".") or len(name) > 128:
        why = (f"character(s) {''.join(bad)!r} not allowed" if bad else
               "a leading '.' is not allowed" if name.startswith(".") else "longer than 128")
        raise error(f"{key} = {name!r}: {why}; expected letters, digits, '.', '_', '-'")
    return name


def read_ship_file(path: str | Path) -> dict[str, Any]:
    """Read a ship TOML file and check its table structure (not the values).

    Raises
    ------
    ParameterError
        Unreadable TOML or a missing ``[ship]`` name/model/family.
    """
    p = Path(path)
    doc = read_toml(p, "a TOML parameter file")
    ship = doc.get("ship")
    if not isinstance(ship, dict):
        raise ParameterError(f"{p}: table [ship] is missing")
    for key in ("name", "model", "family"):
        if not isinstance(ship.get(key), str) or not ship[key]:
            raise ParameterError(f"{p}: ship.{key} is missing or not a string")
    try:
        check_ship_name(ship["name"])
    except ParameterError as exc:
        raise ParameterError(f"{p}: {exc}") from None
    if not isinstance(doc.get("parameters"), dict):
        raise ParameterError(f"{p}: table [parameters] is missing")
    prov = doc.get("provenance")
    if not isinstance(prov, dict) or not prov.get("paper"):
        raise ParameterError(f"{p}: provenance.paper is missing: every set cites its source")
    return doc


def load_parameter_file(path: str | Path, specs: Mapping[str, ParamSpec]) -> ParameterSet:
    """Load and validate one ship file against a plant class's specs.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    specs : mapping
        Parameter specs of the plant class named in the file.

    Returns
    -------
    ParameterSet
    """
    doc = read_ship_file(path)
    src = str(path)
    values = validate_parameters(doc["parameters"], specs, source=src)
    ship = doc["ship"]
    return ParameterSet(
        name=ship["name"],
        model=ship["model"],
        family=ship["family"],
        values=values,
        provenance={k: str(v) for k, v in doc.get("provenance", {}).items()},
        description=str(ship.get("description", "")),
        assumptions={k: str(v) for k, v in doc.get("assumptions", {}).items()},
        source_file=src,
    )
