"""The example cases, shots and sessions shipped with the package (``reconstruct._examples``, i.e. ``cases/`` of
the checkout), found with importlib.resources, and copying them somewhere a user can edit them."""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

EXAMPLES_PACKAGE = "reconstruct._examples"
SUFFIXES = {".toml", ".csv"}  # what an example is made of (the package's __init__.py is not an example)


def examples_dir() -> Path:
    """The folder of the shipped examples (inside the installed package)."""
    return Path(str(resources.files(EXAMPLES_PACKAGE)))  # pip installs packages unpacked: a folder on disk


def example_files() -> list[Path]:
    """Every example file, relative to :func:`examples_dir` (cases, shots, sessions, their CSVs and data)."""
    root = examples_dir()
    return sorted(p.relative_to(root) for p in root.rglob("*")
                  if p.is_file() and p.suffix in SUFFIXES and "__pycache__" not in p.parts)


def conflicts(target: Path) -> list[Path]:
    """The files a copy into ``target`` would overwrite (or cannot write: a folder in the way)."""
    return [target / rel for rel in example_files() if (target / rel).exists()]


def copy_examples(target: Path, force: bool = False) -> list[Path]:
    """Copy every example into ``target`` (relative layout kept, so sessions find their CSVs); returns the files
    written. Refuses (FileExistsError listing them) to overwrite existing files unless ``force``."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise NotADirectoryError(str(target))
    existing = conflicts(target)
    if existing and not force:
        raise FileExistsError(existing)
    blocked = [p for p in existing if p.is_dir()]
    if blocked:
        raise IsADirectoryError(blocked)
    root = examples_dir()
    written = []
    for rel in example_files():
        dest = target / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(root / rel, dest)
        written.append(dest)
    return written
