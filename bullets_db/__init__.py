"""The shipped bullet database: one TOML file per bullet (docs/bullets_db.md).

This folder is importable as ``reconstruct._bullets_db`` (mapped in pyproject.toml) only so that
``importlib.resources`` finds it the same way in a wheel and in a checkout; it holds no code.
"""
