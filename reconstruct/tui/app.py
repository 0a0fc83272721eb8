"""The Textual application: four screens over one shared state (the case being edited, the session, the shot).

    python -m reconstruct.tui.app [CASE.toml | SESSION.toml | SHOT.toml]
"""

from __future__ import annotations

import sys
from pathlib import Path

from textual.actions import SkipAction
from textual.app import App
from textual.binding import Binding
from textual.screen import ModalScreen
from textual.widgets import Input

from reconstruct.errors import InputError
from reconstruct.tui import adapters
from reconstruct.tui.screens.case import CaseScreen
from reconstruct.tui.screens.diagnose import DiagnoseScreen
from reconstruct.tui.screens.dialogs import Confirm, LoadError, OpenFile
from reconstruct.tui.screens.help import HelpScreen
from reconstruct.tui.screens.simulate import SimulateScreen, default_shot_doc
from reconstruct.tui.screens.solve import SolveScreen
from reconstruct.tui.widgets.fields import Field

SCREENS = ("case", "solve", "simulate", "diagnose")


class ReconstructApp(App):
    """reconstruct — forensic exterior ballistics in the terminal."""

    TITLE = "reconstruct"
    CSS_PATH = "app.tcss"
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (110, "-wide")]
    BINDINGS = [
        Binding("f1", "help", "Help", show=False),
        Binding("f2", "goto('case')", "Case", show=False),
        Binding("f3", "goto('solve')", "Solve", show=False),
        Binding("f4", "goto('simulate')", "Simulate", show=False),
        Binding("f5", "goto('diagnose')", "Diagnose", show=False),
        Binding("ctrl+o", "open", "Open"),
        Binding("ctrl+q", "quit", "Quit", priority=True),
        # Tab, shift+Tab and Enter in a form field move the focus at once, in the app's own event loop: as the
        # screen's (non-priority) bindings they ran only after the key had travelled through the focused widget's
        # queue, and keys typed right after them had already been sent to the field just left.
        Binding("tab", "focus_step(1)", "Next field", show=False, priority=True),
        Binding("shift+tab", "focus_step(-1)", "Previous field", show=False, priority=True),
        Binding("enter", "field_enter", "Next field", show=False, priority=True),
    ]

    def __init__(self, path: str | Path | None = None, *, start: str | None = None) -> None:
        super().__init__()
        self.doc: dict = adapters.new_case_doc()
        self.doc_path: Path | None = None
        self.dirty = False
        self.invalid_fields: list[str] = []     # Case-screen fields whose text does not parse
        self.session_path: Path | None = None
        self.shot_doc: dict = default_shot_doc()
        self.shot_path: Path | None = None
        self.last_result = None
        self.last_export: Path | None = None
        self.current = start or "case"
        self._initial_path = Path(path) if path else None
        self._load_error: str | None = None
        self.failed_open: tuple[Path, str, str] | None = None   # (path, error, screen) of a start file not opened
        if self._initial_path is not None:
            try:
                self.current = self._load(self._initial_path)
            except (InputError, OSError) as exc:     # OSError: e.g. a file without read permission
                self._load_error = str(exc)
                self.current = adapters.kind_screen(self._initial_path)
                self.failed_open = (self._initial_path, str(exc), self.current)
        self.current = start or self.current

    # -- loading --------------------------------------------------------------------------------------------
    def _load(self, path: Path) -> str:
        """Read a case, session or shot file into the app state; returns the screen that shows it."""
        kind, doc = adapters.load_file(path)
        if kind == "case":
            self.doc, self.doc_path, self.dirty = doc, path, False
            self.invalid_fields = []
            if self.shot_path is None:
                self._shot_from_case(doc)
            return "case"
        if kind == "session":
            self.session_path = path
            return "diagnose"
        self.shot_doc, self.shot_path = doc, path
        return "simulate"

    def _shot_from_case(self, doc: dict) -> None:
        """With no shot file loaded, the Simulate screen starts from the case's projectile and muzzle velocity."""
        shot = default_shot_doc()
        if isinstance(doc.get("bullet"), str):
            shot["bullet"] = doc["bullet"]
        elif isinstance(doc.get("projectile"), dict):
            shot.pop("bullet", None)
            shot["projectile"] = dict(doc["projectile"])
        mv = adapters.get_path(doc, "launch.muzzle_velocity")
        if isinstance(mv, str):
            shot["launch"]["muzzle_velocity"] = mv
        self.shot_doc = shot
        if self.is_running:
            try:
                self.get_screen("simulate").mark_stale()
            except KeyError:
                pass

    def on_mount(self) -> None:
        self.install_screen(CaseScreen(), "case")
        self.install_screen(SolveScreen(), "solve")
        self.install_screen(SimulateScreen(), "simulate")
        self.install_screen(DiagnoseScreen(), "diagnose")
        self.push_screen(self.current)
        if self._load_error:
            self.show_load_error(self._initial_path, self._load_error)

    def show_load_error(self, path: Path, message: str, back: str = "New case") -> None:
        """The error of a file that cannot be opened stays on screen until the user decides what to do."""
        def chosen(what: str | None) -> None:
            self._load_error = None
            if what == "new" and self.failed_open is not None:
                self.failed_open = None       # the user chose to go on with a new case
                self.get_screen("case").refresh_status()
            if what == "open":
                self.action_open()
            elif what == "quit":
                self.action_quit()
        self.push_screen(LoadError(path, message, back), chosen)

    def open_path(self, path: Path) -> None:
        try:
            target = self._load(path)
        except (InputError, OSError) as exc:
            self.show_load_error(path, str(exc), back="Back")
            return
        self.failed_open = None
        screen = self.get_screen(target)
        if hasattr(screen, "mark_stale"):
            screen.mark_stale()
        if target == "case":
            solve = self.get_screen("solve")
            solve.result = None
        self.notify(f"opened {path}", title=target.capitalize())
        self._switch(target, force_resume=True)

    def new_case(self) -> None:
        self.failed_open = None
        self.doc, self.doc_path, self.dirty = adapters.new_case_doc(), None, False
        self.invalid_fields = []
        screen = self.get_screen("case")
        screen.mark_stale()
        self._switch("case", force_resume=True)

    # -- navigation -----------------------------------------------------------------------------------------
    def _switch(self, name: str, force_resume: bool = False) -> None:
        if self.screen is self.get_screen(name):
            if force_resume:
                self.screen.on_screen_resume()
            return
        self.current = name
        self.switch_screen(name)

    def action_goto(self, name: str) -> None:
        if isinstance(self.screen, ModalScreen):
            return
        self._switch(name)

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def action_open(self) -> None:
        if isinstance(self.screen, ModalScreen):
            return

        def chosen(path: Path | None) -> None:
            if path is None:
                return
            if adapters.kind_screen(path) == "case" and self.dirty:
                self.push_screen(Confirm("Discard the unsaved changes to the current case?"),
                                 lambda yes: self.open_path(path) if yes else None)
            else:
                self.open_path(path)
        self.push_screen(OpenFile(), chosen)

    def action_quit(self) -> None:
        if not self.dirty:
            self.exit()
            return
        if isinstance(self.screen, Confirm) and self.screen.purpose == "quit":
            return
        self.push_screen(Confirm("The case has unsaved changes. Quit without saving them?", purpose="quit"),
                         lambda yes: self.exit() if yes else None)

    # -- keys that move between fields -----------------------------------------------------------------------
    def action_focus_step(self, step: int) -> None:
        if step > 0:
            self.screen.focus_next()
        else:
            self.screen.focus_previous()

    def action_field_enter(self) -> None:
        """Enter in a form field moves on to the next one (elsewhere Enter keeps its own meaning)."""
        w = self.focused
        if not isinstance(w, Input) or not any(isinstance(a, Field) for a in w.ancestors):
            raise SkipAction()           # a dialog's input, a table, a button: Enter is theirs
        self.screen.focus_next()

    # -- the Case screen's projectile, followed by the Simulate screen -------------------------------------------
    def case_projectile_changed(self) -> None:
        """The bullet (or inline projectile) chosen on the Case screen becomes the Simulate screen's, unless a shot
        file is open there (its projectile is the file's)."""
        if self.shot_path is not None:
            return
        doc = self.doc
        if isinstance(doc.get("bullet"), str):
            self.shot_doc.pop("projectile", None)
            self.shot_doc["bullet"] = doc["bullet"]
        elif isinstance(doc.get("projectile"), dict):
            self.shot_doc.pop("bullet", None)
            self.shot_doc["projectile"] = dict(doc["projectile"])
        else:
            return
        try:
            self.get_screen("simulate").follow_projectile()
        except KeyError:
            pass


def needs_terminal() -> str | None:
    """Why the TUI cannot run here, or None. Textual reads keys from stdin and draws on stderr (stdout stays free,
    so `reconstruct tui > file` works): both must be a terminal, else it would write escape codes into a pipe or
    file and wait for keys that never come."""
    streams = {"stdin": sys.stdin, "stderr": sys.__stderr__}
    bad = [name for name, s in streams.items() if s is None or not s.isatty()]
    if bad:
        return (f"reconstruct tui needs a terminal ({' and '.join(bad)} {'is' if len(bad) == 1 else 'are'} not a "
                "terminal); for scripts use the commands: reconstruct solve / simulate / diagnose")
    return None


def run(path: str | Path | None = None, *, headless: bool = False) -> int:
    """Run the application; returns the exit code (2 without a terminal, 70 when it could not start or crashed)."""
    why = None if headless else needs_terminal()
    if why:
        print(f"error: {why}", file=sys.stderr)
        return 2
    app = ReconstructApp(path)
    app.run(headless=headless)
    if app.return_code:
        exc = getattr(app, "_exception", None)
        what = f"{type(exc).__name__}: {exc}" if exc is not None else f"return code {app.return_code}"
        print(f"error: the TUI stopped on an internal error ({what}); this is a bug in reconstruct, please report "
              "it (the traceback is above)", file=sys.stderr)
        return 70
    return 0


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    sys.exit(run(argv[0] if argv else None))


if __name__ == "__main__":
    main()
