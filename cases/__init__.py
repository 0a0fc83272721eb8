"""The example cases, shots and sessions (with their CSVs) that `reconstruct examples` copies out.

This folder is importable as ``reconstruct._examples`` (mapped in pyproject.toml) only so that
``importlib.resources`` finds it the same way in a wheel and in a checkout; it holds no code.
"""
