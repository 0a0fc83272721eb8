"""Quantities with units at the edges of the program (pint); SI floats everywhere inside.

Files and command lines give "2800 ft/s", "168 gr", "0.308 in", "12 MOA", "15 degC".
A bare number where a unit is needed is an error, because a silent unit guess is the
classic source of a wrong forensic answer.

pint loads, and its registry is built, only when a unit outside the few the cases write is first read
(``registry()``; the common ones are converted by ``_PINT_EXACT``, bit for bit as pint does): a command that reads
no other unit never pays for it. The registry keeps pint's parsed definitions in pint's disk cache (``cache_folder=":auto:"``,
the user's cache folder), which makes building it about five times cheaper after the first run; the conversions
are pint's own either way (tests/test_startup.py holds the cached registry to a plain one, unit for unit).
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from typing import TYPE_CHECKING

from reconstruct.errors import InputError

if TYPE_CHECKING:
    import pint

_NUM_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def _import_pint():
    """pint, imported on first use. pint imports dask when it is installed (for quantities holding dask arrays, which
    this program never makes): 0.1-0.2 s of every start. While pint loads, dask is hidden from it, unless dask is
    loaded already or another thread runs (one that might import dask meanwhile)."""
    import sys
    import threading
    if "pint" in sys.modules:
        return sys.modules["pint"]
    hide = "dask" not in sys.modules and threading.active_count() == 1
    if hide:
        sys.modules["dask"] = None   # find_spec("dask") and `import dask` then see no dask
    try:
        import pint
    finally:
        if hide and sys.modules.get("dask", 0) is None:
            del sys.modules["dask"]
    return pint


@lru_cache(maxsize=1)
def registry() -> "pint.UnitRegistry":
    """The one unit registry of the program (built on first use)."""
    return build_registry(":auto:")


def build_registry(cache_folder=":auto:") -> "pint.UnitRegistry":
    """pint's definitions plus the ballistics vocabulary below; ``cache_folder``: pint's disk cache of its parsed
    definitions (":auto:" the user's cache folder, None none). A cache that cannot be used is left alone."""
    pint = _import_pint()
    ureg = None
    if cache_folder is not None:
        try:
            ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=cache_folder)
        except Exception:  # an unwritable cache folder, or a cache file another process is still writing
            ureg = None
    if ureg is None:
        ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    # Ballistics vocabulary pint lacks or names differently.
    ureg.define("MOA = arcminute = moa")
    ureg.define("mil_angle = 2 * pi / 6400 * radian = NATO_mil")
    ureg.define("fps = foot / second")
    ureg.define("percent_rh = 1 = pct")
    return ureg


# kind -> (pint dimensionality string, SI unit used inside, human description)
KINDS: dict[str, tuple[str, str, str]] = {
    "length": ("[length]", "m", "a length such as '0.308 in' or '300 m'"),
    "mass": ("[mass]", "kg", "a mass such as '168 gr' or '10.9 g'"),
    "velocity": ("[length]/[time]", "m/s", "a speed such as '2800 ft/s' or '853 m/s'"),
    "acceleration": ("[length]/[time]**2", "m/s**2", "an acceleration such as '9.81 m/s^2'"),
    "angle": ("", "rad", "an angle such as '2.5 deg', '12 MOA' or '3 mrad'"),
    "angular_velocity": ("1/[time]", "rad/s", "an angular rate such as '36 rad/s' or '2000 rpm'"),
    "time": ("[time]", "s", "a time such as '1.2 s' or '30 ms'"),
    "temperature": ("[temperature]", "K", "a temperature such as '15 degC', '59 degF' or '288.15 K'"),
    "pressure": ("[mass]/[length]/[time]**2", "Pa", "a pressure such as '1013.25 hPa' or '29.92 inHg'"),
    "density": ("[mass]/[length]**3", "kg/m**3", "a density such as '1.225 kg/m^3'"),
    "area": ("[length]**2", "m**2", "an area"),
    "inertia": ("[mass]*[length]**2", "kg*m**2", "a moment of inertia such as '0.15 kg*m^2'"),
    "force": ("[mass]*[length]/[time]**2", "N", "a force such as '17600 N'"),
    "bc": ("[mass]/[length]**2", "lb/in**2", "a ballistic coefficient in lb/in^2 (a bare number is taken as lb/in^2)"),
}


# The units the cases and bullets_db write, per kind: (factor, offset) to SI, so that a value in one of them is read
# without loading pint (0.13 s import + 0.05 s registry of every start). Each is pint's own conversion to the last
# bit — value * factor + offset is what pint computes for these (tests/test_startup.py holds every entry to pint
# over thousands of values); any other unit, and every error, goes through pint.
_PINT_EXACT: dict[str, dict[str, tuple[float, float]]] = {
    "length": {"m": (1.0, 0.0), "mm": (0.001, 0.0), "cm": (0.01, 0.0), "km": (1000.0, 0.0), "in": (0.0254, 0.0),
               "ft": (0.30479999999999996, 0.0), "yd": (0.9144, 0.0)},
    "velocity": {"m/s": (1.0, 0.0), "ft/s": (0.30479999999999996, 0.0), "fps": (0.30479999999999996, 0.0)},
    "mass": {"kg": (1.0, 0.0), "g": (0.001, 0.0), "gr": (6.479891000000001e-05, 0.0), "lb": (0.4535923700000001, 0.0)},
    "angle": {"deg": (0.017453292519943295, 0.0), "rad": (1.0, 0.0), "mrad": (0.001, 0.0),
              "MOA": (0.00029088820866572163, 0.0)},
    "time": {"s": (1.0, 0.0), "ms": (0.001, 0.0)},
    "temperature": {"K": (1.0, 0.0), "degC": (1.0, 273.15), "degF": (5.0 / 9.0, 255.37222222222223)},
    "pressure": {"Pa": (1.0, 0.0), "hPa": (100.0, 0.0), "kPa": (1000.0, 0.0), "mbar": (100.0, 0.0),
                 "inHg": (3386.3886403409997, 0.0)},
    "inertia": {"kg*m**2": (1.0, 0.0)},
    "force": {"N": (1.0, 0.0)},
    "angular_velocity": {"rad/s": (1.0, 0.0)},
    "density": {"kg/m**3": (1.0, 0.0)},
    "acceleration": {"m/s**2": (1.0, 0.0)},
}


def _split(text: str) -> tuple[float, str]:
    """(number, unit text in pint's spelling; "" for none) of '2800 ft/s'; ValueError when no number leads."""
    text = text.strip().replace("°", " deg ").replace("%", " percent")
    m = _NUM_UNIT.match(text)
    if not m:
        raise ValueError(text)
    return float(m.group(1)), m.group(2).strip().replace("^", "**")


def to_si(value, kind: str, *, field: str, source: str | None = None, allow_bare: bool = False) -> float:
    """Convert ``value`` (a string with units, or a number if ``allow_bare``) into an SI float.

    Raises InputError naming ``source`` and ``field`` on a bare number, a wrong dimension,
    NaN/inf, or text pint cannot read.
    """
    dim, si_unit, human = KINDS[kind]
    if isinstance(value, bool):
        raise InputError(source, field, human, value)
    if isinstance(value, (int, float)):
        if not allow_bare:
            raise InputError(source, field, human + " (a bare number has no unit)", value)
        number = float(value)
        if not math.isfinite(number):
            raise InputError(source, field, "a finite number", value)
        return number
    if not isinstance(value, str):
        raise InputError(source, field, human, value)
    try:
        number, unit_text = _split(value)
    except ValueError:
        raise InputError(source, field, human, value) from None
    exact = _PINT_EXACT.get(kind, {}).get(unit_text)
    if exact is not None and math.isfinite(number):
        return number * exact[0] + exact[1]
    try:
        unit = registry().Unit(unit_text) if unit_text else None
    except Exception:
        raise InputError(source, field, human, value) from None
    if not math.isfinite(number):
        raise InputError(source, field, "a finite number", value)
    if unit is None:
        if not allow_bare:
            raise InputError(source, field, human + " (the unit is missing)", value)
        return number
    pint = _import_pint()   # loaded by registry() already
    ureg = registry()
    try:
        q = ureg.Quantity(number, unit)
        if kind == "angle":
            if not q.dimensionless or str(unit) in ("percent", "dimensionless"):
                raise pint.DimensionalityError(unit, "radian")
            return float(q.to("radian").magnitude)
        return float(q.to(si_unit).magnitude)
    except (pint.DimensionalityError, pint.UndefinedUnitError, AttributeError, ValueError):
        raise InputError(source, field, human, value) from None


def percent(value, *, field: str, source: str | None = None) -> float:
    """Relative humidity and similar: a bare number in percent or '40 %'."""
    if isinstance(value, str):
        text = value.strip().rstrip("%").strip()
        try:
            number = float(text)
        except ValueError:
            raise InputError(source, field, "a percentage such as 40 or '40 %'", value) from None
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        number = float(value)
    else:
        raise InputError(source, field, "a percentage such as 40 or '40 %'", value)
    if not math.isfinite(number):
        raise InputError(source, field, "a finite percentage", value)
    return number


def bare(value, *, field: str, source: str | None = None, positive: bool = False) -> float:
    """A conventionally unit-less number (Cd, form factor, BC in lb/in^2)."""
    if isinstance(value, str):
        return to_si(value, "bc", field=field, source=source, allow_bare=True) if positive else float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, field, "a number", value)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(source, field, "a finite number", value)
    if positive and number <= 0:
        raise InputError(source, field, "a positive number", value)
    return number


def cell_number(cell: str, *, field: str, source: str | None = None, expected: str = "a number") -> float:
    """A CSV cell's number (in its column's unit): InputError naming the field when it is none, or not finite."""
    try:
        x = float(cell)
    except ValueError:
        raise InputError(source, field, expected, cell) from None
    if not math.isfinite(x):
        raise InputError(source, field, "a finite number", cell)
    return x


# Conversion constants used where papers work in FPS units.
FT = 0.3048
INCH = 0.0254
GRAIN = 64.79891e-6
LB = 0.45359237
YARD = 0.9144
FPS = FT
