"""A shot to simulate: projectile, atmosphere, wind, launch and model settings (SHOT.toml)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from reconstruct.constants import G0
from reconstruct import limits

from reconstruct.projectiles import bullets
from reconstruct.errors import InputError
from reconstruct.projectiles.projectile import Projectile
from reconstruct.units import to_si
from reconstruct.physics.wind import ConstantWind, LayeredWind, Wind
from reconstruct.physics.atmosphere import StandardAtmosphere, atmosphere_from_table
from reconstruct.physics.wind import from_profile

SOLVERS = ("point-mass", "point-mass-2d", "flat-fire", "flat-fire-analytic", "mpm", "6dof", "rocket-6dof")
METHODS = ("auto", "rk4", "dopri5")


@dataclass
class Launch:
    muzzle_velocity: float          # m/s
    quadrant_elevation: float = 0.0  # rad
    azimuth: float = 0.0            # rad, clockwise from north
    muzzle_height: float = 0.0      # m above the ground plane
    latitude: float | None = None   # rad; Coriolis only when given
    muzzle_yaw: tuple = (0.0, 0.0)       # rad (pitch, yaw) of the axis to the velocity, 6-DOF only
    muzzle_yaw_rate: tuple = (0.0, 0.0)  # rad/s (q0, r0), 6-DOF only


@dataclass
class ModelSettings:
    solver: str = "point-mass"
    method: str = "auto"            # compiled RK4 where it applies (point mass, constant wind), else DOPRI5
    dt: float = 0.002               # s, RK4 step
    rtol: float = 1e-9
    atol: float = 1e-9
    max_step: float = 0.05          # s, DOPRI5 cap (tabulated Cd has kinks)
    step_range: float | None = None  # output every this many metres downrange
    step_time: float | None = None   # or every this many seconds
    ranges: tuple | None = None      # or at these ranges (m)
    max_range: float | None = None   # stop here (m)
    max_time: float = 300.0          # s
    gravity: float = G0
    # attribute -> (field, text as typed) of the settings the user gave: the numerics checks name them
    given: dict = field(default_factory=dict, compare=False, repr=False)


@dataclass
class Shot:
    projectile: Projectile
    atmosphere: object
    launch: Launch
    wind: Wind = field(default_factory=ConstantWind)
    model: ModelSettings = field(default_factory=ModelSettings)
    source: str | None = None
    inputs: dict = field(default_factory=dict)  # path -> role, for provenance
    warnings: list = field(default_factory=list)  # plausible-but-unusual inputs (reconstruct.limits)


def check_keys(table, allowed, prefix, source):
    """``table`` must be a dict whose keys are all in ``allowed``: else an InputError naming ``prefix.key`` (every
    input file's tables are read through it, so an unknown or misspelt field is never ignored)."""
    if not isinstance(table, dict):
        raise InputError(source, prefix, "a table", table)
    for key in table:
        if key not in allowed:
            raise InputError(source, f"{prefix}.{key}", "one of " + ", ".join(sorted(allowed)), "unknown field")


def parse_projectile(doc: dict, source: str | None, base_dir: Path | None) -> Projectile:
    if "bullet" in doc and "projectile" in doc:
        raise InputError(source, "bullet", "either `bullet = \"id\"` or a [projectile] table, not both", None)
    if "bullet" in doc:
        if not isinstance(doc["bullet"], str):
            raise InputError(source, "bullet", "a bullet id string", doc["bullet"])
        return bullets.load(doc["bullet"], source=source, field="bullet")
    if "projectile" in doc:
        tab = doc["projectile"]
        if isinstance(tab, dict) and "bullet" in tab:
            extra = {k: v for k, v in tab.items() if k != "bullet"}
            conv = extra.pop("bc_conversion", None)
            if extra:
                raise InputError(source, f"projectile.{next(iter(extra))}", "no other field beside `bullet` (and bc_conversion)", "unknown field")
            return bullets.load(tab["bullet"], source=source, field="projectile.bullet", bc_conversion=conv)
        return bullets.projectile_from_table(tab, source=source, base_dir=base_dir)
    raise InputError(source, "projectile", "`bullet = \"<id>\"` or a [projectile] table", None)


def parse_launch(t: dict, source, *, need_qe=True) -> Launch:
    check_keys(t, {"muzzle_velocity", "quadrant_elevation", "azimuth", "muzzle_height", "latitude",
                    "muzzle_velocity_sigma", "muzzle_yaw", "muzzle_yaw_rate"}, "launch", source)
    if "muzzle_velocity" not in t:
        raise InputError(source, "launch.muzzle_velocity", "a speed such as '2800 ft/s'", None)
    mv = checked(t["muzzle_velocity"], "velocity", "muzzle_velocity", "launch.muzzle_velocity", source)
    qe = 0.0
    if "quadrant_elevation" in t:
        qe = checked(t["quadrant_elevation"], "angle", "quadrant_elevation", "launch.quadrant_elevation", source)
    elif need_qe:
        raise InputError(source, "launch.quadrant_elevation", "an angle such as '2.5 deg'", None)
    az = checked(t["azimuth"], "angle", "azimuth", "launch.azimuth", source) if "azimuth" in t else 0.0
    mh = checked(t["muzzle_height"], "length", "muzzle_height", "launch.muzzle_height", source) if "muzzle_height" in t else 0.0
    lat = None
    if "latitude" in t:
        lat = checked(t["latitude"], "angle", "latitude", "launch.latitude", source)
    yaw = _pair(t, "muzzle_yaw", "angle", source)
    rate = _pair(t, "muzzle_yaw_rate", "angular_velocity", source)
    return Launch(mv, qe, az, mh, lat, yaw, rate)


def _pair(t, key, kind, source):
    """Two quantities (pitch, yaw) such as ["0.5 deg", "0 deg"]; default zero."""
    if key not in t:
        return (0.0, 0.0)
    v = t[key]
    if not isinstance(v, list) or len(v) != 2:
        raise InputError(source, f"launch.{key}", "two quantities [pitch, yaw], e.g. ['0 deg', '0.5 deg']", v)
    return tuple(checked(x, kind, key, f"launch.{key}[{j}]", source) for j, x in enumerate(v))


def checked(value, unit_kind: str, limit_kind: str, field_name: str, source, *, allow_bare: bool = False) -> float:
    """A quantity converted to SI and checked against its stated ranges (reconstruct/limits.py)."""
    v = to_si(value, unit_kind, field=field_name, source=source, allow_bare=allow_bare)
    return limits.check(limit_kind, v, source=source, field=field_name, typed=value)


def parse_wind(t: dict, source) -> Wind:
    check_keys(t, {"tail", "cross", "vertical", "layers", "by"}, "wind", source)
    if "layers" in t:
        by = t.get("by", "range")
        if by not in ("range", "height"):
            raise InputError(source, "wind.by", "'range' or 'height'", by)
        starts, vecs = [], []
        if not isinstance(t["layers"], list) or not t["layers"]:
            raise InputError(source, "wind.layers", "one or more layers such as [{from = '0 m', cross = '2 m/s'}]",
                             t["layers"])
        for j, layer in enumerate(t["layers"]):
            f = f"wind.layers[{j}]"
            check_keys(layer, {"from", "tail", "cross", "vertical"}, f, source)
            if "from" not in layer:
                raise InputError(source, f + ".from", f"the {by} where this layer starts, e.g. '0 m'", None)
            starts.append(checked(layer["from"], "length", "wind_layer_from", f + ".from", source))
            if starts[-1] in starts[:-1]:
                raise InputError(source, f + ".from", f"each layer starting at its own {by} (layer "
                                 f"{starts.index(starts[-1])} starts there too)", layer["from"])
            vecs.append(tuple(checked(layer.get(c, "0 m/s"), "velocity", "wind", f"{f}.{c}", source)
                              for c in ("tail", "vertical", "cross")))
        if starts != sorted(starts):
            raise InputError(source, "wind.layers", "layers in increasing order of 'from'",
                             [layer.get("from") for layer in t["layers"]])
        return LayeredWind(by, tuple(starts), tuple(vecs))
    comps = {c: checked(t[c], "velocity", "wind", f"wind.{c}", source) if c in t else 0.0
             for c in ("tail", "cross", "vertical")}
    return ConstantWind(tail=comps["tail"], vertical=comps["vertical"], cross=comps["cross"])


def parse_model(t: dict, source) -> ModelSettings:
    check_keys(t, {"solver", "method", "dt", "rtol", "atol", "max_step", "step", "ranges", "max_range",
                    "max_time", "gravity", "gravity_override"}, "model", source)
    m = ModelSettings()
    m.given = {k: (f"model.{k}", t[k]) for k in ("dt", "max_step", "max_time", "step", "ranges", "max_range") if k in t}
    if "solver" in t:
        if t["solver"] not in SOLVERS:
            raise InputError(source, "model.solver", "one of " + ", ".join(SOLVERS), t["solver"])
        m.solver = t["solver"]
    if "method" in t:
        if t["method"] not in METHODS:
            raise InputError(source, "model.method", "'auto', 'rk4' or 'dopri5'", t["method"])
        m.method = t["method"]
    for key in ("dt", "max_step", "max_time"):
        if key in t:
            setattr(m, key, checked(t[key], "time", key, f"model.{key}", source))
    for key in ("rtol", "atol"):
        if key in t:
            if isinstance(t[key], bool) or not isinstance(t[key], (int, float)) or not t[key] > 0:
                raise InputError(source, f"model.{key}", "a positive number", t[key])
            setattr(m, key, limits.check(key, float(t[key]), source=source, field=f"model.{key}", typed=t[key]))
    override = t.get("gravity_override", False)
    if not isinstance(override, bool):
        raise InputError(source, "model.gravity_override", "true or false", override)
    if override and "gravity" not in t:
        raise InputError(source, "model.gravity", "a gravity with gravity_override = true", None)
    if "gravity" in t:
        m.gravity = checked(t["gravity"], "acceleration", "gravity_override" if override else "gravity",
                            "model.gravity", source)
    if "step" in t:
        try:
            m.step_range = to_si(t["step"], "length", field="model.step", source=source)
        except InputError:
            try:
                m.step_time = to_si(t["step"], "time", field="model.step", source=source)
            except InputError:
                raise InputError(source, "model.step", "an output step in range ('50 m') or time ('0.1 s')", t["step"]) from None
        if not (m.step_range or m.step_time) or (m.step_range or m.step_time) <= 0:
            raise InputError(source, "model.step", "a positive step", t["step"])
        if m.step_range:
            limits.check("output_step_range", m.step_range, source=source, field="model.step", typed=t["step"])
        else:
            limits.check("output_step_time", m.step_time, source=source, field="model.step", typed=t["step"])
    if "ranges" in t:
        if not isinstance(t["ranges"], list) or not t["ranges"]:
            raise InputError(source, "model.ranges", "a list of ranges such as ['100 m', '200 m']", t["ranges"])
        limits.check_count("output_rows", len(t["ranges"]), source=source, field="model.ranges",
                           typed=f"a list of {len(t['ranges'])} ranges")
        rs = tuple(checked(r, "length", "output_range", f"model.ranges[{j}]", source) for j, r in enumerate(t["ranges"]))
        m.ranges = tuple(sorted(rs))
    if "max_range" in t:
        m.max_range = checked(t["max_range"], "length", "max_range", "model.max_range", source)
    return m


def parse_atmosphere(t: dict | None, source, base_dir):
    if t is None:
        return StandardAtmosphere()
    return atmosphere_from_table(t, source)


SHOT_KEYS = {"bullet", "projectile", "launch", "atmosphere", "wind", "model", "shot", "title", "description"}


def shot_from_dict(doc: dict, source: str | None = None, base_dir: Path | None = None, *,
                   check_numerics: bool = True) -> Shot:
    """A Shot from a parsed SHOT.toml. Plausible-but-unusual values end up in ``Shot.warnings``; with
    ``check_numerics`` the [model] steps are judged against the flight (reconstruct.limits)."""
    with limits.collecting() as warns:
        check_keys(doc, SHOT_KEYS, "(top level)", source)
        proj = parse_projectile(doc, source, base_dir)
        if "launch" not in doc:
            raise InputError(source, "launch", "a [launch] table with muzzle_velocity and quadrant_elevation", None)
        launch = parse_launch(doc["launch"], source)
        atmos = parse_atmosphere(doc.get("atmosphere"), source, base_dir)
        wind = wind_for(doc, atmos, launch, source)
        model = parse_model(doc.get("model", {}), source)
        shot = Shot(proj, atmos, launch, wind, model, source)
        if check_numerics:
            limits.check_shot_numerics(shot)
    shot.warnings = warns
    return shot


def wind_for(doc: dict, atmos, launch: Launch, source) -> Wind:
    """[wind] if given; otherwise the wind columns of a measured profile atmosphere, if it has them."""
    if "wind" in doc:
        return parse_wind(doc["wind"], source)
    if getattr(atmos, "has_wind", False):
        return from_profile(atmos.wind_height_m, atmos.wind_speed_mps, atmos.wind_from_deg, launch.azimuth, atmos.altitude_m)
    return ConstantWind()


def read_toml(path) -> dict:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(str(path), "(file)", "an existing, readable TOML file", "not found") from None
    except IsADirectoryError:
        raise InputError(str(path), "(file)", "a TOML file, not a directory", None) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), "(file)", f"valid TOML ({exc})", None) from None
    except UnicodeDecodeError:
        raise InputError(str(path), "(file)", "a UTF-8 text TOML file", None) from None


def referenced_files(doc: dict, path) -> dict:
    """Files a SHOT/CASE/SESSION document names besides itself (bullet database files, a cd_file, an atmosphere
    profile), path -> role: for provenance, and so that no output of the command may replace them."""
    base = Path(path).parent
    found: dict = {}
    proj = doc.get("projectile")
    names = doc.get("bullet")
    if isinstance(proj, dict):
        names = names or proj.get("bullet")
        if isinstance(proj.get("cd_file"), str):
            cd = Path(proj["cd_file"])
            found[str(cd if cd.is_absolute() else base / cd)] = "drag table (projectile.cd_file)"
    for b in (names if isinstance(names, list) else [names]):
        if isinstance(b, str):
            try:
                found[str(bullets.entry_path(b))] = f"bullet file ({b})"
            except (KeyError, InputError):
                pass
    atm = doc.get("atmosphere")
    if isinstance(atm, dict) and isinstance(atm.get("profile"), str):
        pr = Path(atm["profile"])
        found[str(pr if pr.is_absolute() else base / pr)] = "atmosphere profile"
    return found


def load_shot(path) -> Shot:
    path = Path(path)
    doc = read_toml(path)
    shot = shot_from_dict(doc, str(path), path.parent)
    shot.inputs = {str(path): "shot", **referenced_files(doc, path)}
    return shot

