"""What every command shares: consoles, exit codes, and the one way an error reaches the user.

Exit codes (docs/formats.md, "Exit codes"):
  0 a result · 2 bad input or a refused output path (nothing written) · 3 `solve`: the evidence is contradictory ·
  70 an internal error (a bug: the message says how to see the traceback) · 130 interrupted (SIGINT) ·
  143 terminated (SIGTERM).

Errors go to stderr, never hard-wrapped when stderr is not a terminal (scripts and logs get one line). With
``--json`` a failure also prints one object ``{"error": {...}}`` on stdout, so a script need not parse stderr.
"""

from __future__ import annotations

import json
import sys

import typer

from reconstruct.errors import InputError

EXIT_OK = 0
EXIT_INPUT = 2
EXIT_CONTRADICTION = 3
EXIT_INTERNAL = 70
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


def _console(stderr: bool):
    from rich.console import Console  # deferred: Rich loads on the first print, not for --help
    stream = sys.stderr if stderr else sys.stdout
    tty = stream.isatty()
    # Off a terminal Rich would wrap at 80 columns; a long error must stay one line for grep and logs.
    return Console(stderr=stderr, soft_wrap=not tty, width=None if tty else 10_000)


def __getattr__(name: str):
    """``out`` (stdout) and ``err`` (stderr), the shared Rich consoles: made on first use, then plain attributes."""
    if name in ("out", "err"):
        console = _console(name == "err")
        globals()[name] = console
        return console
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _shared(name: str):
    return getattr(sys.modules[__name__], name)   # through __getattr__ the first time


# Set by the --debug flag of the main callback: show tracebacks of internal errors.
state = {"debug": False}


def error_object(exc: BaseException, kind: str = "input") -> dict:
    """The machine-readable form of an error (the ``error`` member of the --json failure object)."""
    d: dict = {"kind": kind, "message": str(exc)}
    if isinstance(exc, InputError):
        d.update(source=exc.source, field=exc.field, expected=exc.expected,
                 got=None if exc.got is None else str(exc.got))
    return d


def print_json_error(exc: BaseException, kind: str = "input", code: int = EXIT_INPUT) -> None:
    print(json.dumps({"error": dict(error_object(exc, kind), exit_code=code)}), flush=True)


def say_error(message: str) -> None:
    """One error line on stderr; the message is printed literally ([solver] stays [solver])."""
    from rich.markup import escape
    _shared("err").print(f"[bold red]error:[/] {escape(str(message))}", highlight=False)


def say_warning(message: str) -> None:
    from rich.markup import escape
    _shared("err").print(f"[yellow]warning:[/] {escape(str(message))}", highlight=False)


def fail(exc: BaseException | str, code: int = EXIT_INPUT, *, json_out: bool = False, kind: str = "input"):
    """Report an error (stderr, and stdout as JSON with --json) and exit with ``code``."""
    say_error(str(exc))
    if json_out:
        print_json_error(exc if isinstance(exc, BaseException) else ValueError(exc), kind, code)
    raise typer.Exit(code)


_compile_notice = None


def announce_compiles() -> None:
    """From now on, say on stderr when a numba kernel is compiled rather than loaded from its disk cache: the first
    run after an install or an update of the code compiles for seconds (every kernel is ``cache=True``; later runs
    load it in milliseconds), and a user should know why this run is slow. Call it in a command that runs compiled
    kernels, once its arguments are parsed; it imports numba (a command that uses the kernels imports it anyway)."""
    global _compile_notice
    if _compile_notice is not None:
        return
    try:
        from numba.core import event
    except Exception:  # no numba: the numpy engine, nothing is compiled
        return

    class CompileNotice(event.Listener):
        depth = 0

        def on_start(self, ev):
            if self.depth == 0:   # a kernel's callees compile inside it: one line for the kernel
                disp = ev.data["dispatcher"]
                name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}".removeprefix("reconstruct.")
                print(f"compiling {name} (first run after an install or update; cached for later runs) ...",
                      file=sys.stderr, flush=True)
            self.depth += 1

        def on_end(self, ev):
            self.depth -= 1

    _compile_notice = CompileNotice()
    event.register("numba:compile", _compile_notice)
