"""The help screen: what each screen does and its keys."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Markdown

HELP = """\
# reconstruct — terminal workbench

Move between screens with the function keys; every screen shows its keys in the footer.

| key | screen / action |
|---|---|
| **F2** | Case: the case file — projectile, launch, evidence, constraints |
| **F3** | Solve: where did the shot come from? |
| **F4** | Simulate: one shot, one or two models |
| **F5** | Diagnose: a model against measured data |
| **F1** | this help |
| **ctrl+o** | open a case, session or shot (from `cases/` or a path) |
| **ctrl+q** | quit (asks first when the case has unsaved changes) |
| **Tab / shift+Tab** | next / previous field (the focused one is highlighted); Enter in a field moves on |

## Case (F2)
Fields take quantities with units: `2650 fps` and `808 m/s` are both fine; a wrong or missing unit shows a
message under the field, and only valid values go into the case. The line at the bottom says whether the whole
case is ready to solve. **ctrl+n** new case, **ctrl+s** save (a new file, or over the original after you confirm),
**ctrl+b** pick a bullet. Evidence tab: **ctrl+g** adds an item (empty: the case is not complete until its position and direction are
entered), **ctrl+y** deletes the selected one, **alt+↑ / alt+↓** move it up or down the path (the first item is the
one the bullet struck first). **ctrl+PageDown / ctrl+PageUp** move between the tabs.
Positions are East, North, Up in metres (`12 m, 3 m, 1.1 m`); azimuths clockwise from north; a descending path
angle is negative.

## Solve (F3)
**ctrl+r** runs the inverse solver in the background (the sample count is the field at the top; fewer is faster),
**escape** cancels it. The table gives the estimate and the credible region; the plan view (East–North) and the
side view (distance back from the first impact – height) show candidate paths, shooter samples, the evidence
and the straight-line estimate; in a terminal narrower than 110 columns **F6** switches between the table and
the two views (all three side by side when wider). **ctrl+e** exports a rerun recording (.rrd), **ctrl+t** the report (Markdown).

## Simulate (F4)
Choose a bullet (**ctrl+b** to pick; it follows the bullet chosen on the Case screen unless a shot file is open), muzzle velocity, elevation, wind and a model; optionally a second model to
compare. **ctrl+r** runs. Tabs: table, height, drift and speed against range. **ctrl+e** exports a recording.

## Diagnose (F5)
Open a measured-data session, run the nominal model, see the residuals and the candidate causes with their
evidence scores (ΔBIC); **ctrl+r** runs the diagnosis, **ctrl+a** accepts the highlighted candidate and shows
its gain; **ctrl+e** exports the recording, **ctrl+t** the report, **ctrl+l** the extended model file.
"""


class HelpScreen(ModalScreen[None]):
    BINDINGS = [Binding("escape,f1,q", "close", "Close")]

    def compose(self) -> ComposeResult:
        with VerticalScroll(classes="dialog wide tall", id="help"):
            yield Markdown(HELP)

    def action_close(self) -> None:
        self.dismiss(None)
