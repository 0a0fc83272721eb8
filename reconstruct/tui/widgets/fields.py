"""A labelled form field whose text is checked as the user types, with the same parsers the files go through.

"2650 fps" and "808 m/s" are both fine for a speed; "808" (no unit) or "808 kg" shows the message inline under the
field, and the document is only updated with values that parse.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.validation import ValidationResult, Validator
from textual.widgets import Input, Label, Static

from reconstruct.tui.adapters import check_field, format_field


class _Check(Validator):
    def __init__(self, kind: str, field: str, optional: bool):
        super().__init__()
        self.kind, self.field, self.optional = kind, field, optional

    def validate(self, value: str) -> ValidationResult:
        if not value.strip():
            return self.success() if self.optional else self.failure("required")
        _, err = check_field(value, self.kind, self.field)
        return self.success() if err is None else self.failure(err)


class FieldChanged(Message):
    """A field was edited. With ``error`` None it holds a valid ``value`` (None: the optional field was cleared);
    otherwise ``error`` says what is wrong and the value must not be used."""

    def __init__(self, field: "Field", key: str, value, error: str | None = None) -> None:
        super().__init__()
        self.field = field
        self.key = key
        self.value = value
        self.error = error


class Field(Vertical):
    """label | input, and a message line that appears when the input is not valid."""

    DEFAULT_CSS = """
    Field { height: auto; }
    Field > Horizontal { height: 1; }
    Field Label.field-label { width: 22; padding-right: 1; color: $text-muted; }
    Field Input { width: 1fr; }
    Field .field-error { color: $error; height: auto; padding-left: 22; display: none; }
    Field.-error .field-error { display: block; }
    Field.-stacked > Horizontal { height: 2; layout: vertical; }
    Field.-stacked Label.field-label { width: 100%; }
    Field.-stacked .field-error { padding-left: 0; }
    """

    def __init__(self, label: str, key: str, kind: str = "text", value=None, *, optional: bool = False,
                 placeholder: str = "", help: str = "", id: str | None = None, stacked: bool = False) -> None:
        super().__init__(id=id, classes="-stacked" if stacked else None)
        self.label, self.key, self.kind, self.optional = label, key, kind, optional
        self._initial = format_field(value, kind)
        hint = _hint(kind)
        self._placeholder = placeholder or ((f"optional; {hint}" if hint else "optional") if optional else hint)
        self.help = help
        self.error: str | None = None

    def compose(self) -> ComposeResult:
        with Horizontal():
            yield Label(self.label, classes="field-label")
            yield Input(self._initial, placeholder=self._placeholder, compact=True,
                        validators=[_Check(self.kind, self.key, self.optional)], valid_empty=self.optional,
                        tooltip=self.help or None, id=f"in-{self.id}" if self.id else None)
        yield Static("", classes="field-error")

    @property
    def input(self) -> Input:
        return self.query_one(Input)

    @property
    def value(self) -> str:
        return self.input.value

    def set_value(self, text: str) -> None:
        self.input.value = text

    def on_input_changed(self, event: Input.Changed) -> None:
        event.stop()
        text = event.value
        if not text.strip():
            err = None if self.optional else "required"
            val = None
        else:
            val, err = check_field(text, self.kind, self.key)
        self.error = err
        self.set_class(err is not None, "-error")
        self.query_one(".field-error", Static).update(f"⚠ {err}" if err else "")
        self.post_message(FieldChanged(self, self.key, val, err))


def _hint(kind: str) -> str:
    return {
        "velocity": "e.g. 2650 fps or 808 m/s", "angle": "e.g. 2 deg or 12 MOA", "length": "e.g. 1.5 m or 12 in",
        "mass": "e.g. 168 gr or 10.9 g", "time": "e.g. 0.1 s", "bare": "a number", "int": "a whole number",
        "vec3:length": "E, N, U e.g. 12 m, 3 m, 1.1 m", "range2:length": "low, high e.g. 1.2 m, 1.8 m",
        "vec3:bare": "three numbers e.g. 0, -1, 0", "percent": "e.g. 40 %", "temperature": "e.g. 15 degC",
        "pressure": "e.g. 1013 hPa",
    }.get(kind, "")
