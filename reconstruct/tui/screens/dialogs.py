"""Small modal dialogs: ask for a path, confirm, open a file from cases/, pick a bullet."""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, DataTable, Input, Label, OptionList, Static
from textual.widgets.option_list import Option

from reconstruct.errors import InputError
from reconstruct.tui import adapters


class PathPrompt(ModalScreen[Path | None]):
    """Ask for a file path (Enter accepts, Escape cancels)."""

    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, title: str, default: str = "", ok: str = "OK") -> None:
        super().__init__()
        self.title_text, self.default, self.ok = title, default, ok

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title")
            yield Input(self.default, id="path", placeholder="path/to/file")
            yield Static("", id="path-error", classes="error")
            with Horizontal(classes="buttons"):
                yield Button(self.ok, variant="primary", id="ok")
                yield Button("Cancel", id="cancel")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self._accept()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "ok":
            self._accept()
        else:
            self.dismiss(None)

    def _accept(self) -> None:
        text = self.query_one("#path", Input).value.strip()
        if not text:
            self.query_one("#path-error", Static).update("⚠ a file name, please")
            return
        p = Path(text).expanduser()
        if p.is_dir():
            self.query_one("#path-error", Static).update("⚠ that is a folder: give a file name")
            return
        if not p.parent.exists():
            self.query_one("#path-error", Static).update(f"⚠ folder {p.parent} does not exist")
            return
        self.dismiss(p)

    def action_cancel(self) -> None:
        self.dismiss(None)


class Confirm(ModalScreen[bool]):
    """Yes / No (y / n / Escape)."""

    BINDINGS = [Binding("y", "yes", "Yes"), Binding("n,escape", "no", "No")]

    def __init__(self, question: str, purpose: str = "") -> None:
        super().__init__()
        self.question = question
        self.purpose = purpose        # e.g. "quit": the app does not ask the same question twice

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.question, classes="dialog-title")
            with Horizontal(classes="buttons"):
                yield Button("Yes (y)", variant="warning", id="yes")
                yield Button("No (n)", variant="primary", id="no")

    def on_mount(self) -> None:
        self.query_one("#no", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_yes(self) -> None:
        self.dismiss(True)

    def action_no(self) -> None:
        self.dismiss(False)


class LoadError(ModalScreen[str | None]):
    """A file could not be opened: its error stays until the user chooses (open another, a new case, quit)."""

    BINDINGS = [Binding("ctrl+o", "choose('open')", "Open another", priority=True),
                Binding("escape", "choose('new')", "Back"),
                Binding("ctrl+q", "choose('quit')", "Quit", priority=True)]

    def __init__(self, path, message: str, back: str = "New case") -> None:
        super().__init__()
        self.path, self.message, self.back = path, message, back

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog wide", id="load-error"):
            yield Label(f"Could not open {self.path}", classes="dialog-title error")
            yield Static(self.message, id="load-error-message", markup=False)
            yield Static("Nothing was loaded from this file; fix it and open it again.", classes="note")
            with Horizontal(classes="buttons"):
                yield Button("Open another (ctrl+o)", variant="primary", id="open")
                yield Button(f"{self.back} (esc)", id="new")
                yield Button("Quit (ctrl+q)", id="quit")

    def on_mount(self) -> None:
        self.query_one("#open", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id)

    def action_choose(self, what: str) -> None:
        self.dismiss(what)


class OpenFile(ModalScreen[Path | None]):
    """Open an example from cases/ (cases, sessions, shots) or type a path."""

    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def compose(self) -> ComposeResult:
        root = adapters.cases_dir()
        self.files = adapters.list_example_files()
        with Vertical(classes="dialog wide"):
            yield Label("Open a case, session or shot (Enter opens; Tab to type a path)", classes="dialog-title")
            opts = []
            for kind, p in self.files:
                try:
                    rel = p.relative_to(root)
                except ValueError:
                    rel = p
                opts.append(Option(f"{kind:8} {rel}", id=str(p)))
            yield OptionList(*opts, id="files")
            yield Input(placeholder="or a path: my_case.toml", id="path")
            yield Static("", id="path-error", classes="error")

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(Path(event.option.id))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        p = Path(event.value.strip()).expanduser()
        if not p.is_file():
            self.query_one("#path-error", Static).update(f"⚠ no such file: {p}")
            return
        self.dismiss(p)

    def action_cancel(self) -> None:
        self.dismiss(None)


GROUP_KEY = "group:"  # row key of a heading row in the bullet table


class BulletTable(Vertical):
    """Search box + table over bullets_db; Enter on a row selects the bullet (posts DataTable.RowSelected)."""

    select_current = True

    DEFAULT_CSS = """
    BulletTable { height: 1fr; }
    BulletTable Input { margin-bottom: 0; }
    BulletTable DataTable { height: 1fr; }
    """

    def compose(self) -> ComposeResult:
        yield Input(placeholder="search bullets: e.g. 308 175, 9mm, m80", id="bullet-search", compact=True)
        yield DataTable(id="bullet-table", cursor_type="row", zebra_stripes=True)

    def on_mount(self) -> None:
        try:
            self.rows = adapters.bullet_rows()
        except InputError as exc:        # a broken bullet database: say so, the rest of the app goes on
            self.rows = []
            self.app.notify(str(exc), severity="error", title="Bullet database", timeout=12, markup=False)
        t = self.query_one(DataTable)
        t.add_columns("id", "calibre", "gr", "BC")
        self._fill(self.rows)
        self.select_id(getattr(self.app, "doc", {}).get("bullet") if self.select_current else None)

    def select_id(self, bid: str | None) -> None:
        t = self.query_one(DataTable)
        if bid:
            try:
                t.move_cursor(row=t.get_row_index(bid))
            except Exception:
                pass

    def _fill(self, rows) -> None:
        t = self.query_one(DataTable)
        t.clear()
        # small arms first, then artillery, then rockets, each under a heading row (headings cannot be selected):
        # a picker for a crime scene should not mix pistol bullets with a 105 mm shell
        order = {c: k for k, c in enumerate(adapters.BULLET_CATEGORIES)}
        group = None
        for r in sorted(rows, key=lambda r: (order.get(r.get("category"), 9), r["id"])):
            if r.get("category") != group:
                group = r.get("category")
                t.add_row(f"── {group} ──", "", "", "", key=GROUP_KEY + str(group))
            t.add_row(r["id"], str(r["calibre"]), f"{r['mass_gr']:.0f}", adapters.short_bc(r), key=r["id"])
        if t.row_count > 1:
            t.move_cursor(row=1)   # on the first bullet, not on its heading

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        if str(event.row_key.value).startswith(GROUP_KEY):   # a heading, not a bullet
            event.stop()

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "bullet-search":
            event.stop()
            self._fill(adapters.filter_bullets(self.rows, event.value))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "bullet-search":
            event.stop()
            self.query_one(DataTable).focus()


class PickBullet(ModalScreen[str | None]):
    BINDINGS = [Binding("escape", "cancel", "Cancel")]

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog wide tall"):
            yield Label("Pick a bullet (type to search, ↓ to the table, Enter selects)", classes="dialog-title")
            yield BulletTable()

    def on_mount(self) -> None:
        self.query_one("#bullet-search").focus()

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.dismiss(str(event.row_key.value))

    def action_cancel(self) -> None:
        self.dismiss(None)


def ask_output_path(app, title: str, default: str, ok: str, write) -> None:
    """Ask for an output file; writing over an existing file asks first. ``write(path)`` does the work."""
    def chosen(path: Path | None) -> None:
        if path is None:
            return
        if path.exists():
            app.push_screen(Confirm(f"{path} exists. Overwrite it?"), lambda yes: write(path) if yes else None)
        else:
            write(path)
    app.push_screen(PathPrompt(title, default, ok), chosen)
