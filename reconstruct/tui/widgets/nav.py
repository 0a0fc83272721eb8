"""The one-line bar at the top of every screen: which screen you are on, the keys to the others, the file."""

from __future__ import annotations

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget
from textual.widgets import TabbedContent

SCREENS = (("F2", "Case", "case"), ("F3", "Solve", "solve"), ("F4", "Simulate", "simulate"),
           ("F5", "Diagnose", "diagnose"), ("F1", "Help", "help"))


class NavBar(Widget):
    DEFAULT_CSS = """
    NavBar { height: 1; background: $panel; color: $text; }
    """
    info: reactive[str] = reactive("")

    def __init__(self, active: str, **kw) -> None:
        super().__init__(**kw)
        self.active = active

    def render(self) -> Text:
        t = Text(no_wrap=True, overflow="ellipsis")
        if self.size.width >= 100:
            t.append(" reconstruct ", style="bold")
        for key, label, name in SCREENS:
            if name == self.active:
                t.append(f" {key} {label} ", style="bold reverse")
            else:
                t.append(f" {key} ", style="bold")
                t.append(f"{label} ", style="dim")
        if self.info:
            room = self.size.width - t.cell_len - 2
            info = self.info
            if len(info) > room and "/" in info:      # a path that does not fit: its file name, whole
                info = info.rsplit("/", 1)[1]
            info = info if len(info) <= room else "…" + info[-(room - 1):] if room > 1 else ""
            t.append("  " + info, style="italic")
        return t


def cycle_tabs(screen, selector: str, step: int) -> None:
    """Move a TabbedContent ``step`` tabs on (the ctrl+PageDown / ctrl+PageUp keys of every screen)."""
    tc = screen.query_one(selector, TabbedContent)
    ids = [p.id for p in tc.query("TabPane")]
    if not ids:
        return
    i = ids.index(tc.active) if tc.active in ids else 0
    tc.active = ids[(i + step) % len(ids)]
