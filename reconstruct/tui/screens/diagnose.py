"""Diagnose screen: a model against measured data — residuals, candidate causes with evidence, accept, gain.

Runs ``reconstruct.diagnosis.diagnose.diagnose`` on a session (SESSION.toml) in a worker, exactly as ``reconstruct diagnose``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Button, DataTable, Footer, Static, TabbedContent, TabPane

from reconstruct.errors import InputError
from reconstruct.tui import adapters
from reconstruct.tui.widgets.nav import NavBar, cycle_tabs
from reconstruct.tui.widgets.fields import Field
from reconstruct.tui.widgets.plots import Plot
from reconstruct.tui.screens.dialogs import ask_output_path

QUANTS = (("y", 2, "height", "m"), ("z", 3, "lateral", "m"), ("v", 4, "speed", "m/s"), ("t", 0, "time", "s"))


class DiagnoseScreen(Screen):
    BINDINGS = [
        Binding("ctrl+r", "run", "Diagnose"),
        Binding("ctrl+a", "accept", "Accept", priority=True),
        Binding("ctrl+e", "export_rrd", ".rrd", priority=True),
        Binding("ctrl+t", "export_report", "Report"),
        Binding("ctrl+l", "export_model", "Model"),
        Binding("f6", "next_view", "View"),
        Binding("ctrl+pagedown", "tab(1)", "Next tab", show=False, priority=True),
        Binding("ctrl+pageup", "tab(-1)", "Prev tab", show=False, priority=True),
    ]

    def action_tab(self, step: int) -> None:
        cycle_tabs(self, "#dg-tabs", step)

    def __init__(self) -> None:
        super().__init__()
        self.view: adapters.DiagnoseView | None = None
        self.session = None
        self._stale = False

    def compose(self) -> ComposeResult:
        yield NavBar("diagnose")
        with Horizontal(id="dg-top"):
            yield Field("session", "session", "text", str(self.app.session_path or ""), id="dg-path",
                        placeholder="SESSION.toml (ctrl+o opens from cases/)")
            yield Button("Diagnose", id="dg-run", variant="primary", compact=True)
        yield Static("", id="dg-status")
        with Horizontal(id="dg-body"):
            with Vertical(id="dg-left"):
                yield DataTable(id="dg-candidates", cursor_type="row", zebra_stripes=True)
                yield Static("", id="dg-gain")
            with TabbedContent(id="dg-tabs"):
                for q, _, label, unit in QUANTS:
                    with TabPane(label.capitalize(), id=f"dg-tab-{q}"):
                        yield Plot(f"{label} residual (observed − model)", "range (m)", f"residual ({unit})",
                                   id=f"dg-plot-{q}")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = "Diagnose"
        t = self.query_one("#dg-candidates", DataTable)
        t.add_columns("effect", "ΔBIC", "sel", "rnd", "fitted")
        self.query_one("#dg-tabs").set_class(True, "-off")
        if self.app.session_path:
            self._status("ctrl+r runs the diagnosis")
        else:
            self._status("open a session (ctrl+o, or type its path above), then ctrl+r")

    def action_next_view(self) -> None:
        """In a narrow terminal the candidates or the residual plots (both when wide)."""
        left, tabs = self.query_one("#dg-left"), self.query_one("#dg-tabs")
        off = left.has_class("-off")
        left.set_class(not off, "-off")
        tabs.set_class(off, "-off")

    def mark_stale(self) -> None:
        self._stale = True

    def on_screen_resume(self) -> None:
        if self._stale:
            self._stale = False
            self.query_one("#dg-path", Field).set_value(str(self.app.session_path or ""))
            self.view = None
            self._status("ctrl+r runs the diagnosis")

    def _status(self, text: str, bad: bool = False) -> None:
        s = self.query_one("#dg-status", Static)
        s.update(text)
        s.set_class(bad, "-bad")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "dg-run":
            self.action_run()

    def _load(self):
        text = self.query_one("#dg-path", Field).value.strip()
        if not text:
            raise InputError("diagnose screen", "session", "the path of a SESSION.toml", None)
        return adapters.load_session(Path(text))

    def action_run(self) -> None:
        try:
            self.session = self._load()
        except InputError as exc:
            self._status(f"⚠ {exc}", True)
            return
        self._status("diagnosing…")
        self.run_diagnosis(self.session, None)

    def action_accept(self) -> None:
        if self.view is None or self.session is None:
            self.app.notify("diagnose first (ctrl+r)", severity="warning")
            return
        t = self.query_one("#dg-candidates", DataTable)
        if t.row_count == 0:
            return
        effect = str(t.get_row_at(t.cursor_row)[0])
        self._status(f"fitting the model extended by {effect}…")
        self.run_diagnosis(self.session, [effect])

    @work(thread=True, exclusive=True, group="diagnose")
    def run_diagnosis(self, session, effects: list[str] | None) -> None:
        def say(msg: str) -> None:
            self.app.call_from_thread(self._status, msg.strip())
        try:
            view = adapters.diagnose_session(session, effects=effects, accept_all=effects is not None, progress=say)
        except (InputError, ValueError) as exc:
            self.app.call_from_thread(self._status, f"⚠ {exc}", True)
            return
        self.app.call_from_thread(self.show, view, effects is None)

    def show(self, view: adapters.DiagnoseView, full: bool) -> None:
        self.view = view
        r = view.result
        if full:
            t = self.query_one("#dg-candidates", DataTable)
            t.clear()
            rows = adapters.candidate_rows(r)
            # the fitted values are never cut: they wrap, one parameter a line, in the room the other columns leave
            used = sum(max([len(h)] + [len(row[k]) for row in rows]) + 2 for h, k in
                       (("effect", 0), ("ΔBIC", 2), ("sel", 4), ("rnd", 1)))
            room = max(16, (t.size.width or self.app.size.width) - used - 4)
            for eff, rnd, dbic, fit, sel in rows:
                lines = [ln for part in fit.split("; ") for ln in textwrap.wrap(part, room, break_on_hyphens=False)]
                t.add_row(eff, dbic, sel, rnd, "\n".join(lines) or "", height=max(1, len(lines)))
        g = (r.get("gain") or {})
        ins, held = g.get("in_sample") or {}, g.get("held_out") or {}
        lines = [f"[b]{r.get('conclusion', '')}[/b]"]
        if view.accepted:
            lines.append(f"extended by: {', '.join(view.accepted)}")
            if ins.get("reduction_percent") is not None:
                lines.append(f"gain in-sample: {ins['reduction_percent']:.1f} % "
                             f"(norm. RMS {ins['rms_normalized_nominal']:.3g} → {ins['rms_normalized_extended']:.3g})")
            if held.get("reduction_percent") is not None:
                lines.append(f"gain held-out (leave one shot out): {held['reduction_percent']:.1f} %")
            elif held.get("note"):
                lines.append(f"held-out: {held['note']}")
        self.query_one("#dg-gain", Static).update("\n".join(lines))
        for q, j, _label, _unit in QUANTS:
            m = view.compared[:, j]
            series = []
            if m.any():
                order = np.argsort(view.distance[m])
                x = view.distance[m][order]
                series.append({"x": [x[0], x[-1]], "y": [0, 0], "kind": "line", "color": "gray"})
                series.append({"x": x, "y": (view.observed[m, j] - view.nominal[m, j])[order], "kind": "scatter",
                               "marker": "x", "color": "red", "label": "nominal"})
                if view.accepted:
                    series.append({"x": x, "y": (view.observed[m, j] - view.extended[m, j])[order],
                                   "kind": "scatter", "marker": "o", "color": "green",
                                   "label": "+ " + ", ".join(view.accepted)})
            self.query_one(f"#dg-plot-{q}", Plot).draw(series)
        # open the residual tab of the quantity the nominal model misses most (in units of its sigmas)
        worst, score = None, -1.0
        for q, j, _, _ in QUANTS:
            m = view.compared[:, j]
            if m.any():
                z = float(np.sqrt(np.mean(((view.observed[m, j] - view.nominal[m, j]) / view.sigmas[m, j]) ** 2)))
                if z > score:
                    worst, score = q, z
        if worst:
            self.query_one("#dg-tabs", TabbedContent).active = f"dg-tab-{worst}"
        nom = r.get("nominal", {}).get("rms") or {}
        rms = ", ".join(f"{k} {v:.3g}" for k, v in nom.items() if v is not None)
        self._status(f"done: nominal RMS {rms}; ctrl+a accepts the highlighted effect")

    def _export(self, title: str, default: str, make) -> None:
        if self.view is None:
            self.app.notify("diagnose first (ctrl+r)", severity="warning")
            return

        def chosen(path: Path) -> None:
            try:
                adapters.write_text(path, make(self.view))
            except OSError as exc:
                self.app.notify(str(exc), severity="error", markup=False)
                return
            self.app.notify(f"wrote {path}", title=title)
        ask_output_path(self.app, title, default, "Write", chosen)

    def action_export_rrd(self) -> None:
        if self.view is None:
            self.app.notify("diagnose first (ctrl+r)", severity="warning")
            return

        def chosen(path: Path) -> None:
            try:
                adapters.diagnose_rrd(self.view, path)
            except (OSError, ValueError) as exc:
                self.app.notify(str(exc), severity="error", markup=False)
                return
            self.app.last_export = Path(path)
            self.app.notify(f"wrote {path}", title="Recording")
        ask_output_path(self.app, "Export the diagnosis recording to", "diagnosis.rrd", "Export", chosen)

    def action_export_model(self) -> None:
        self._export("Write the extended model file to", "extended-model.toml", adapters.diagnose_model_file)

    def action_export_report(self) -> None:
        self._export("Write the diagnosis report to", "diagnosis-report.md", adapters.diagnose_report)
