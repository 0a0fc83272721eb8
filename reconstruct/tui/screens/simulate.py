"""Simulate screen: one shot with a chosen bullet, model and conditions; optionally a second model to compare.

The form becomes a SHOT document and goes through ``reconstruct.inputs.shot.shot_from_dict`` and
``reconstruct.flight.simulate.simulate`` — the same calls as ``reconstruct simulate``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, VerticalScroll
from textual.screen import Screen
from textual.widgets import (Button, DataTable, Footer, Label, Select, Static, TabbedContent,
                             TabPane)

from reconstruct.errors import InputError
from reconstruct.tui import adapters
from reconstruct.tui.widgets.nav import NavBar, cycle_tabs
from reconstruct.tui.widgets.fields import Field
from reconstruct.tui.widgets.plots import Plot
from reconstruct.tui.screens.dialogs import PickBullet, ask_output_path
from reconstruct.output.report import provenance

FORM = [
    # (label, key in the shot doc, kind, optional, placeholder)
    ("muzzle velocity", "launch.muzzle_velocity", "velocity", False, "2650 fps"),
    ("elevation (QE)", "launch.quadrant_elevation", "angle", False, "0.5 deg"),
    ("azimuth", "launch.azimuth", "angle", True, "0 deg"),
    ("muzzle height", "launch.muzzle_height", "length", True, "0 m"),
    ("latitude", "launch.latitude", "angle", True, "none: no Coriolis"),
    ("altitude", "atmosphere.altitude", "length", True, "0 m (sea level)"),
    ("temperature", "atmosphere.temperature", "temperature", True, "standard"),
    ("pressure", "atmosphere.pressure", "pressure", True, "standard (station)"),
    ("humidity", "atmosphere.humidity", "percent", True, "0 %"),
    ("crosswind (→)", "wind.cross", "velocity", True, "0 m/s"),
    ("tailwind", "wind.tail", "velocity", True, "0 m/s"),
    ("max range", "model.max_range", "length", True, "to the ground"),
    ("output step", "model.step", "length", True, "solver steps"),
]


def default_shot_doc() -> dict:
    return {"bullet": "sierra-2200-308-168-hpbt",
            "launch": {"muzzle_velocity": "2650 fps", "quadrant_elevation": "0.5 deg", "muzzle_height": "1.5 m"},
            "model": {"solver": "point-mass", "max_range": "1000 m", "step": "50 m"}}


class SimulateScreen(Screen):
    BINDINGS = [
        Binding("ctrl+r", "run", "Run"),
        Binding("ctrl+b", "pick_bullet", "Bullet"),
        Binding("ctrl+e", "export_rrd", "Export .rrd", priority=True),
        Binding("ctrl+pagedown", "tab(1)", "Next tab", show=False, priority=True),
        Binding("ctrl+pageup", "tab(-1)", "Prev tab", show=False, priority=True),
    ]

    def action_tab(self, step: int) -> None:
        cycle_tabs(self, "#sim-tabs", step)

    def __init__(self) -> None:
        super().__init__()
        self.results: dict[str, object] = {}
        self._stale = False

    def compose(self) -> ComposeResult:
        doc = self.app.shot_doc
        solvers = adapters.solvers()
        model_a = adapters.get_path(doc, "model.solver") or "point-mass"
        yield NavBar("simulate")
        with Horizontal(id="sim-main"):
            with VerticalScroll(id="sim-form"):
                has_inline = "projectile" in doc and "bullet" not in doc
                yield Field("bullet", "bullet", "bullet", doc.get("bullet"), optional=has_inline, id="sim-bullet",
                            placeholder="(from the file)" if has_inline else "id or alias; ctrl+b picks",
                            stacked=True)    # a label of its own line: the whole id fits
                for label, key, kind, optional, hint in FORM:
                    yield Field(label, key, kind, adapters.get_path(doc, key), optional=optional,
                                id="sim-" + key.replace(".", "-"), placeholder=hint)
                yield Horizontal(Label("model", classes="field-label"),
                                 Select([(s, s) for s in solvers], value=model_a if model_a in solvers else solvers[0],
                                        allow_blank=False, compact=True, id="sim-model-a"), classes="select-row")
                yield Horizontal(Label("compare with", classes="field-label"),
                                 Select([("(none)", "none")] + [(s, s) for s in solvers], value="none",
                                        allow_blank=False, compact=True, id="sim-model-b"), classes="select-row")
                yield Button("Run (ctrl+r)", id="sim-run", variant="primary", compact=True)
                yield Static("", id="sim-status")
            with TabbedContent(id="sim-tabs"):
                with TabPane("Table", id="sim-tab-table"):
                    yield DataTable(id="sim-table", zebra_stripes=True)
                with TabPane("Height", id="sim-tab-height"):
                    yield Plot("Height above the line of departure", "range (m)", "height (m)", id="sim-height")
                with TabPane("Drift", id="sim-tab-drift"):
                    yield Plot("Drift (right +)", "range (m)", "drift (m)", id="sim-drift")
                with TabPane("Speed", id="sim-tab-speed"):
                    yield Plot("Speed", "range (m)", "speed (m/s)", id="sim-speed")
                with TabPane("Summary", id="sim-tab-summary"):
                    yield Static("", id="sim-summary")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = "Simulate"
        failed = self.app.failed_open
        self.query_one(NavBar).info = (str(self.app.shot_path) if self.app.shot_path else
                                       f"{failed[0]} (not opened)" if failed and failed[2] == "simulate" else "")

    def mark_stale(self) -> None:
        self._stale = True

    def follow_projectile(self) -> None:
        """The Case screen chose another bullet: show it here (the other fields keep what was typed)."""
        if not self.is_mounted:
            return           # composed later, from app.shot_doc
        bid = self.app.shot_doc.get("bullet")
        f = self.query_one("#sim-bullet", Field)
        if isinstance(bid, str) and not f.optional:
            f.set_value(bid)
        else:
            self.mark_stale()    # an inline projectile (or back from one): the bullet field changes its meaning

    def on_screen_resume(self) -> None:
        if self._stale:
            self._stale = False
            self.call_next(self._reload)

    async def _reload(self) -> None:
        await self.recompose()
        self.on_mount()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "sim-run":
            self.action_run()

    def action_pick_bullet(self) -> None:
        def picked(bid: str | None) -> None:
            if bid:
                self.query_one("#sim-bullet", Field).set_value(bid)
        self.app.push_screen(PickBullet(), picked)

    # -- building the shot -----------------------------------------------------------------------------------
    def shot_doc(self) -> dict:
        """The SHOT document the form describes (starting from the loaded shot file, if any)."""
        base = copy.deepcopy(self.app.shot_doc)
        bad = [f for f in self.query(Field) if f.error]
        if bad:
            raise InputError("simulate form", bad[0].key, bad[0].error.removeprefix("expected "), bad[0].value)
        bullet = self.query_one("#sim-bullet", Field).value.strip()
        if bullet:
            base.pop("projectile", None)
            base["bullet"] = adapters.check_field(bullet, "bullet", "bullet")[0]
        for _, key, _kind, _opt, _hint in FORM:
            text = self.query_one("#sim-" + key.replace(".", "-"), Field).value.strip()
            adapters.set_path(base, key, text or None)
        for k in ("ranges", "step"):
            if k == "ranges" and adapters.get_path(base, "model.step"):
                base.get("model", {}).pop("ranges", None)
        base.setdefault("model", {})
        return base

    def action_run(self) -> None:
        failed = self.app.failed_open
        if failed is not None and failed[2] == "simulate":
            self._status(Text(f"⚠ {failed[0]} was not opened: {failed[1]}"), True)  # literal: [case], [model]
            return
        try:
            doc = self.shot_doc()
        except InputError as exc:
            self._status(f"⚠ {exc}", True)
            return
        a = self.query_one("#sim-model-a", Select).value
        b = self.query_one("#sim-model-b", Select).value
        models = [a] + ([b] if b not in ("none", a) else [])
        self._status("running…")
        self.run_models(doc, models)

    @work(thread=True, exclusive=True, group="simulate")
    def run_models(self, doc: dict, models: list[str]) -> None:
        out = {}
        try:
            for m in models:
                shot, tr = adapters.simulate_doc(doc, m)
                out[m] = (shot, tr)
        except InputError as exc:
            self.app.call_from_thread(self._status, f"⚠ {exc}", True)
            return
        except Exception as exc:  # a solver failing must not take the screen down
            self.app.call_from_thread(self._status, f"⚠ {type(exc).__name__}: {exc}", True)
            return
        self.app.call_from_thread(self.show, out)

    def _status(self, text: str, bad: bool = False) -> None:
        s = self.query_one("#sim-status", Static)
        s.update(text)
        s.set_class(bad, "-bad")

    # -- results ---------------------------------------------------------------------------------------------
    def show(self, out: dict) -> None:
        self.results = out
        names = list(out)
        t = self.query_one("#sim-table", DataTable)
        t.clear(columns=True)
        cols = ["x (m)", "t (s)"]
        for n in names:
            tag = "" if len(names) == 1 else f" {_short(n)}"
            cols += [f"y{tag} (m)", f"z{tag} (m)", f"v{tag} (m/s)"]
        if len(names) == 1:
            cols.append("Mach")
        t.add_columns(*cols)
        ref = out[names[0]][1]
        xs = ref.pos[:, 0]
        for i, x in enumerate(xs):
            row = [f"{x:.1f}", f"{ref.t[i]:.3f}"]
            for n in names:
                tr = out[n][1]
                if n == names[0]:
                    y, z, v = tr.pos[i, 1], tr.pos[i, 2], tr.speed[i]
                else:
                    y, z, v = (_at(tr, x, tr.pos[:, 1]), _at(tr, x, tr.pos[:, 2]), _at(tr, x, tr.speed))
                row += [f"{y:.3f}", f"{z:.3f}", f"{v:.1f}"]
            if len(names) == 1:
                row.append(f"{ref.mach[i]:.3f}")
            t.add_row(*row)
        colors = ["cyan", "orange", "green"]
        for pid, idx in (("#sim-height", 1), ("#sim-drift", 2), ("#sim-speed", None)):
            series = []
            for k, n in enumerate(names):
                tr = out[n][1]
                y = tr.speed if idx is None else tr.pos[:, idx]
                series.append({"x": tr.pos[:, 0], "y": y, "label": n, "color": colors[k % 3]})
            self.query_one(pid, Plot).draw(series)
        lines = []
        for n in names:
            shot, tr = out[n]
            sm = tr.summary
            lines.append(f"[b]{n}[/b]  {shot.projectile.name} — {shot.projectile.drag.label}")
            for label, key, spec in (("range to muzzle height (m)", "range_m", ".1f"), ("apex (m)", "apex_m", ".3f"),
                                     ("time of flight (s)", "tof_s", ".3f"),
                                     ("impact velocity (m/s)", "impact_velocity_mps", ".1f"),
                                     ("impact angle (deg)", "impact_angle_deg", ".3f"), ("drift (m)", "drift_m", ".3f")):
                v = sm.get(key)
                lines.append(f"  {label:28} {'—' if v is None else format(v, spec)}")
            lines.append(f"  path ends: {sm.get('end', '')}")
            lines += [f"  note: {x}" for x in tr.notes]
            lines.append("")
        self.query_one("#sim-summary", Static).update("\n".join(lines))
        sm = out[names[0]][1].summary
        rng = f"range to muzzle height {sm['range_m']:.0f} m" if sm.get("range_m") else \
            f"path ends at {sm.get('end_x_m', 0):.0f} m"
        self._status(f"done: {', '.join(names)}; {rng}")

    def action_export_rrd(self) -> None:
        if not self.results:
            self.app.notify("run first (ctrl+r)", severity="warning")
            return

        def chosen(path: Path) -> None:
            shot = next(iter(self.results.values()))[0]
            prov = provenance(list(shot.inputs) + ([str(self.app.shot_path)] if self.app.shot_path else []),
                              settings={"solvers": list(self.results)})
            try:
                adapters.write_trajectories_rrd(path, {n.replace("-", "_"): v[1] for n, v in self.results.items()}, prov)
            except (OSError, ValueError) as exc:
                self.app.notify(str(exc), severity="error", markup=False)
                return
            self.app.last_export = Path(path)
            self.app.notify(f"wrote {path}", title="Recording")
        ask_output_path(self.app, "Export the trajectories to", "simulation.rrd", "Export", chosen)


def _short(name: str) -> str:
    return {"point-mass": "PM", "point-mass-2d": "PM2", "flat-fire": "FF", "flat-fire-analytic": "FFA"}.get(name, name)


def _at(tr, x, values):
    xs = tr.pos[:, 0]
    if x < xs[0] - 1e-6 or x > xs[-1] + 1e-6:
        return float("nan")
    return float(np.interp(x, xs, values))
