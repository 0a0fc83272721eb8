"""The reconstruct terminal application (Textual): case, solve, simulate and diagnose screens.

It may import every folder below `cli/` (through `adapters`, its one bridge to the library); only `cli/tui.py`
imports it (`reconstruct.tui.app`, inside the command: textual loads only for `reconstruct tui`).

Launch with ``reconstruct tui [CASE.toml | SESSION.toml | SHOT.toml]`` or ``python -m reconstruct.tui.app``.
"""
