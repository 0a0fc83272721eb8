"""The package reads top-down (issue 10 item 1): every import between reconstruct's folders points downward,
in the order of the data's flow (so there is no cycle between them). Read from the source with ast (nothing is
imported), so a new upward import fails here with the file and line that made it."""

import ast
from pathlib import Path

import numpy as np

PACKAGE = Path(__file__).resolve().parent.parent / "reconstruct"

# bottom to top, as README's "Layout" (a Shot comes into flight/ from inputs/); one rank may hold several parts
# that do not import each other (inverse, diagnosis, firing)
LAYERS = [
    {"errors", "constants", "files", "data"},
    {"units"},
    {"limits"},
    {"physics"},
    {"projectiles"},
    {"inputs"},
    {"flight"},
    {"scaleout"},   # maps independent tasks (in-process or on Dask); flies 6-DOF Monte Carlo; used by firing, validation
    {"inverse", "diagnosis", "firing"},
    {"output"},
    {"validation"},
    {"tui"},
    {"cli"},
]
RANK = {name: k for k, names in enumerate(LAYERS) for name in names}


def _part(module: str) -> str | None:
    """The top-level part of reconstruct a module name falls in ('physics', 'units', ...); None outside."""
    bits = module.split(".")
    if bits[0] != "reconstruct":
        return None
    return bits[1] if len(bits) > 1 else ""


def _edges():
    """(file relative to the package, line, importing part, imported part) for every import of reconstruct."""
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        here = rel.split("/")[0].removesuffix(".py")
        if here == "__init__":  # reconstruct/__init__.py: only __version__
            here = ""
        pkg = ["reconstruct", *rel.split("/")[:-1]]
        for node in ast.walk(ast.parse(path.read_text(), rel)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: resolve against the file's package
                    base = pkg[: len(pkg) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                # `from reconstruct import limits`: the imported names are the parts
                names = [f"{mod}.{a.name}" for a in node.names] if mod == "reconstruct" else [mod]
            for name in names:
                there = _part(name)
                if there is not None and there != here:
                    yield rel, node.lineno, here, there


def test_every_import_between_folders_points_downward():
    up = []
    for rel, line, here, there in _edges():
        if here == "" or there in ("", "__version__"):   # the package's __version__ may be read by anyone
            continue
        if RANK[there] >= RANK[here]:
            up.append(f"reconstruct/{rel}:{line}: {here} imports {there}")
    assert not up, "\n".join(up)


def test_earth_rotation_for_a_batch_is_the_one_function_row_by_row():
    """effects.Setup.omega uses physics.environment.earth_rotation_shot_frame on arrays: each row equals the
    scalar call to the last bit, and a NaN latitude (not given) is no rotation."""
    from reconstruct.diagnosis.effects import Setup
    from reconstruct.physics.environment import earth_rotation_shot_frame

    lat = np.array([0.7, -0.3, np.nan, 1.2])
    az = np.array([0.1, 2.0, 1.0, -2.5])
    s = Setup.neutral(mv=np.full(4, 800.0), qe=np.full(4, 0.01), azimuth=az, lat=lat)
    om = s.omega()
    assert om.shape == (4, 3)
    for k in (0, 1, 3):
        np.testing.assert_array_equal(om[k], earth_rotation_shot_frame(float(lat[k]), float(az[k])))
    np.testing.assert_array_equal(om[2], 0.0)
    assert earth_rotation_shot_frame(0.7, 0.1).shape == (3,)
