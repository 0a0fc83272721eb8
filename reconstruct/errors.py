"""One error type for bad input: it always names the file, the field and what was expected."""

from __future__ import annotations


class InputError(Exception):
    """Bad input from a file or the command line.

    ``source`` is the file (or "command line"), ``field`` the dotted field name,
    ``expected`` a short description of what would have been accepted.
    """

    def __init__(self, source: str | None, field: str, expected: str, got=None):
        self.source = source or "input"
        self.field = field
        self.expected = expected
        self.got = got = _as_typed(got)
        msg = f"{self.source}: field '{field}': expected {expected}"
        if got is not None:
            msg += f", got {got!r}"
        super().__init__(msg)


def _as_typed(v):
    """What the user typed, not an internal repr: numpy scalars and arrays as plain numbers and lists."""
    if hasattr(v, "tolist") and type(v).__module__ == "numpy":
        return v.tolist()
    if isinstance(v, (list, tuple)) and any(type(x).__module__ == "numpy" for x in v):
        return type(v)(_as_typed(x) for x in v)
    return v
