"""Terminal plots (textual-plotext) with a small, safe drawing API."""

from __future__ import annotations

from rich.text import Text
from textual_plotext import PlotextPlot


class Plot(PlotextPlot):
    """A plot that is redrawn from a list of series: (x, y, label, marker, color)."""

    DEFAULT_CSS = """
    Plot { min-height: 8; height: 1fr; }
    """

    def __init__(self, title: str = "", xlabel: str = "", ylabel: str = "", *, id: str | None = None,
                 classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel
        self.series: list[dict] = []
        self.equal_aspect = False

    def on_mount(self) -> None:  # PlotextPlot.on_mount runs too (Textual dispatches along the MRO)
        self.draw(self.series)

    def draw(self, series: list[dict], *, title: str | None = None) -> None:
        """Each series: {"x": [...], "y": [...], "label": str, "kind": "line"|"scatter", "marker": str, "color": str}"""
        self.series = series
        if title is not None:
            self.title = title
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        plt.title(self.title)
        plt.xlabel(self.xlabel)
        plt.ylabel("")     # plotext prints it at the bottom left, beside the x label: see render()
        for s in series:
            x, y = list(map(float, s["x"])), list(map(float, s["y"]))
            if not x:
                continue
            kw = {}
            if s.get("label"):
                kw["label"] = s["label"]
            if s.get("color"):
                kw["color"] = s["color"]
            if s.get("marker"):
                kw["marker"] = s["marker"]
            if s.get("kind") == "scatter":
                plt.scatter(x, y, **kw)
            else:
                plt.plot(x, y, **kw)
        self.refresh()

    def render(self) -> Text:
        """The plot with its y-axis label on a line of its own above the axis (plotext's own y label sits under
        the x axis, where it reads as the x axis's label)."""
        if not self.ylabel:
            return super().render()
        w, h = self.size.width, max(self.size.height - 1, 1)
        self._plot.plotsize(w, h)
        self._plot._set_size(w, h)    # as PlotextPlot.render does (textual-plotext issue 5)
        self._plot.theme(self._get_plotext_theme_name(self.app.theme))
        out = Text(f"↑ {self.ylabel}", style="bold", no_wrap=True, overflow="ellipsis")
        out.append("\n")
        out.append_text(Text.from_ansi(self._plot.build()))
        return out
