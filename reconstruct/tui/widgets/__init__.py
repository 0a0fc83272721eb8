"""Widgets of the reconstruct TUI: unit-aware form fields and terminal plots."""

from reconstruct.tui.widgets.fields import Field, FieldChanged
from reconstruct.tui.widgets.plots import Plot

__all__ = ["Field", "FieldChanged", "Plot"]
