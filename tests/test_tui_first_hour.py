"""The TUI's first-hour problems (issue 9 item 7) and its edges from issue 16 (M10, M12, S15) and issue 15.

Each test drives the application with Textual's pilot at 80×24 (as a person in a small terminal) and checks the
behaviour itself: the focus, the document, what the screen regions cover, the report's SHA-256 list against the
CLI's report.
"""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("textual")
pytest.importorskip("textual_plotext")

from textual import events  # noqa: E402
from textual.widgets import DataTable, Input, ListView, Static  # noqa: E402

from reconstruct.tui import adapters  # noqa: E402
from reconstruct.tui import app as tui_app  # noqa: E402
from reconstruct.tui.app import ReconstructApp  # noqa: E402
from reconstruct.tui.screens.dialogs import Confirm, LoadError  # noqa: E402
from reconstruct.tui.widgets.fields import Field  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "outdoor-rifle-wall-300m.toml"
TWO = ROOT / "cases" / "indoor-pistol-two-perforations.toml"
SESSION = ROOT / "cases" / "sessions" / "radar_308_crosswind.toml"
SMALL = (80, 24)


def run(coro):
    return asyncio.run(coro)


def status(app) -> str:
    return str(app.get_screen("case").query_one("#case-status", Static).render())


async def type_into(pilot, field: Field, text: str):
    field.input.focus()
    await pilot.pause()
    field.input.value = ""
    await pilot.press(*list(text))
    await pilot.pause()


def burst(app, *keys: tuple[str, str | None]) -> None:
    """Keys arriving together, as from a terminal when a person types quickly (no pause between them)."""
    for key, char in keys:
        ev = events.Key(key, char)
        ev.set_sender(app)
        app._driver.send_message(ev)


def mv_list_case(tmp_path) -> Path:
    p = tmp_path / "mv-list.toml"
    p.write_text(CASE.read_text().replace('muzzle_velocity = "790 m/s"', 'muzzle_velocity = ["790 m/s"]'))
    assert '["790 m/s"]' in p.read_text()
    return p


# ------------------------------------------------------------------------------------------------------------
# ctrl+q with unsaved edits asks first
# ------------------------------------------------------------------------------------------------------------
def test_quit_with_unsaved_edits_asks_first():
    async def go():
        app = ReconstructApp(CASE)
        exits = []
        async with app.run_test(size=SMALL) as pilot:
            app.exit = lambda *a, **k: exits.append(1)       # record instead of leaving the test
            await pilot.pause()
            await pilot.press("ctrl+q")                      # nothing edited: quits at once
            await pilot.pause()
            assert exits == [1] and not isinstance(app.screen, Confirm)
            await type_into(pilot, app.screen.query_one("#f-case-title", Field), "edited")
            assert app.dirty
            await pilot.press("ctrl+q")
            await pilot.pause()
            assert isinstance(app.screen, Confirm) and "unsaved" in app.screen.question
            assert exits == [1]
            await pilot.press("ctrl+q")                      # asked once, not twice
            await pilot.pause()
            assert len([s for s in app.screen_stack if isinstance(s, Confirm)]) == 1
            await pilot.press("n")
            await pilot.pause()
            assert exits == [1] and not isinstance(app.screen, Confirm)
            await pilot.press("ctrl+q")
            await pilot.pause()
            await pilot.press("y")
            await pilot.pause()
            assert exits == [1, 1]
    run(go())


# ------------------------------------------------------------------------------------------------------------
# a new evidence item is incomplete until its position and direction are entered
# ------------------------------------------------------------------------------------------------------------
def test_new_evidence_item_is_incomplete_until_position_and_direction_entered():
    async def go():
        app = ReconstructApp(TWO)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            assert "✓ case is complete" in status(app)
            await pilot.press("ctrl+g")
            await pilot.pause()
            new = app.doc["evidence"][2]
            assert new["id"] == "E3" and "position" not in new and "azimuth" not in new
            assert "✓" not in status(app) and "position" in status(app) and "azimuth" in status(app)
            assert case.validate_case() is False
            await type_into(pilot, case.query_one("#f-evidence-2--position", Field), "6.0 m, 7.0 m, 1.2 m")
            await type_into(pilot, case.query_one("#f-evidence-2--position_sigma", Field), "5 mm")
            # a position alone is not enough: the form asks for a direction and the item has none yet
            assert "✓" not in status(app) and "azimuth" in status(app) and "position" not in status(app)
            await type_into(pilot, case.query_one("#f-evidence-2--azimuth", Field), "40 deg")
            await type_into(pilot, case.query_one("#f-evidence-2--path_angle", Field), "-2.5 deg")
            assert "✓" not in status(app) and "angle sigma" in status(app)
            await type_into(pilot, case.query_one("#f-evidence-2--angle_sigma", Field), "2 deg")
            assert "✓ case is complete (3 evidence items)" in status(app), status(app)
    run(go())


def test_changing_the_kind_of_direction_leaves_its_fields_empty():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            case.query_one("#case-tabs").active = "tab-evidence"
            await pilot.pause()
            from textual.widgets import Select
            case.query_one("#ev-kind", Select).value = "ellipse"
            for _ in range(20):                                  # the form is rebuilt in the background
                await pilot.pause(0.05)
                if case.query("#f-evidence-0--surface_normal"):
                    break
            await pilot.pause()
            item = app.doc["evidence"][0]
            assert not any(k in item for k in ("azimuth", "surface_normal", "width"))   # nothing made up
            assert "✓" not in status(app) and "surface normal" in status(app)
    run(go())


# ------------------------------------------------------------------------------------------------------------
# items on a path can be reordered
# ------------------------------------------------------------------------------------------------------------
def test_evidence_items_can_be_reordered():
    async def go():
        app = ReconstructApp(TWO)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            case.query_one("#case-tabs").active = "tab-evidence"
            await pilot.pause()
            lv = case.query_one("#ev-list", ListView)
            lv.focus()
            lv.index = 1
            await pilot.pause()
            assert case.query_one("#f-evidence-1--id", Field).value == "wall"
            await pilot.press("alt+up")
            await pilot.pause()
            assert [e["id"] for e in app.doc["evidence"]] == ["wall", "door"]
            assert [str(i.query_one("Label").render()) for i in lv.children] == ["wall", "door"]
            assert lv.index == 0 and case.query_one("#f-evidence-0--id", Field).value == "wall"
            assert app.dirty
            await pilot.press("alt+up")                     # already first: nothing moves
            await pilot.pause()
            assert [e["id"] for e in app.doc["evidence"]] == ["wall", "door"]
            await pilot.click("#ev-down")
            await pilot.pause()
            assert [e["id"] for e in app.doc["evidence"]] == ["door", "wall"]
            # the order is what the solver reads: the first item is the one struck first
            case_obj = adapters.parse_case(app.doc, str(TWO), TWO.parent)
            assert [e.id for e in case_obj.evidence] == ["door", "wall"]
    run(go())


# ------------------------------------------------------------------------------------------------------------
# the Simulate screen follows the bullet chosen on the Case screen
# ------------------------------------------------------------------------------------------------------------
def test_simulate_follows_the_case_bullet():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            first = app.doc["bullet"]
            await pilot.press("f4")
            await pilot.pause()
            assert app.screen.query_one("#sim-bullet", Field).value == first
            await pilot.press("f2")
            await pilot.pause()
            await pilot.press("ctrl+b")
            await pilot.pause()
            await pilot.press(*list("sierra-308-190"), "enter")
            await pilot.pause()
            await pilot.press("enter")
            await pilot.pause()
            chosen = app.doc["bullet"]
            assert chosen != first and "190" in chosen
            await pilot.press("f4")
            await pilot.pause()
            assert app.screen.query_one("#sim-bullet", Field).value == chosen
            assert app.screen.shot_doc()["bullet"] == chosen
    run(go())


# ------------------------------------------------------------------------------------------------------------
# text typed right after Tab lands in the newly focused field
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["tab", "enter"])
def test_typing_right_after_tab_lands_in_the_new_field(key):
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            idf, title = case.query_one("#f-case-id", Field), case.query_one("#f-case-title", Field)
            idf.input.focus()
            await pilot.pause()
            idf.input.cursor_position = len(idf.value)
            burst(app, (key, None), ("X", "X"), ("Y", "Y"))
            await pilot.pause()
            await pilot.pause()
            assert app.focused is title.input
            assert idf.value == "outdoor-rifle-wall-300m"
            assert title.value == "XY"                      # the text was selected on focus: typing replaces it
            burst(app, ("shift+tab", None), ("Z", "Z"))
            await pilot.pause()
            assert app.focused is idf.input and idf.value == "Z" and title.value == "XY"
    run(go())


# ------------------------------------------------------------------------------------------------------------
# the focused field is clearly visible
# ------------------------------------------------------------------------------------------------------------
def test_the_focused_field_is_clearly_visible():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            a, b = case.query_one("#f-case-id", Field), case.query_one("#f-case-title", Field)
            a.input.focus()
            await pilot.pause()
            la, lb = a.query_one("Label.field-label"), b.query_one("Label.field-label")
            # the focused input's background stands apart from an unfocused one (not a 5 % tint)
            fa, fb = a.input.rich_style.bgcolor.triplet, b.input.rich_style.bgcolor.triplet   # as drawn
            assert max(abs(x - y) for x, y in zip(fa, fb, strict=True)) > 40, (fa, fb)
            # and its label is marked: its own background and bold
            assert la.styles.background != lb.styles.background and la.styles.background.a > 0
            assert la.styles.text_style.bold and not lb.styles.text_style.bold
            b.input.focus()
            await pilot.pause()
            assert b.query_one("Label.field-label").styles.text_style.bold and not la.styles.text_style.bold
    run(go())


# ------------------------------------------------------------------------------------------------------------
# at 80×24 the footer, fitted values and ids are not cut off
# ------------------------------------------------------------------------------------------------------------
def _footer_fits(app):
    from textual.widgets._footer import FooterKey
    keys = list(app.screen.query(FooterKey))
    assert keys, "no footer keys"
    for k in keys:
        r = k.region
        assert r.width >= len(k.description) + 2 and r.right <= app.size.width, (k.key, k.description, r)


def test_80x24_footer_ids_and_fitted_values_fit(tmp_path):
    async def go():
        app = ReconstructApp(TWO)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            for key in ("f2", "f3", "f4", "f5"):
                await pilot.press(key)
                await pilot.pause()
                _footer_fits(app)
            # evidence ids in the list
            await pilot.press("f2")
            await pilot.pause()
            case = app.screen
            case.query_one("#case-tabs").active = "tab-evidence"
            await pilot.pause()
            for item, e in zip(case.query_one("#ev-list", ListView).children, app.doc["evidence"], strict=True):
                assert item.query_one("Label").region.width >= len(e["id"])
            long_id = "entry-hole-interior-door"                  # wider than the list: wraps, whole
            await type_into(pilot, case.query_one("#f-evidence-0--id", Field), long_id)
            assert app.doc["evidence"][0]["id"] == long_id
            lab = case.query_one("#ev-list", ListView).children[0].query_one("Label")
            side = case.query_one("#ev-side").region
            assert lab.region.right <= side.right and lab.region.width * lab.region.height >= len(long_id)
            assert str(lab.render()) == long_id
            # the longest bullet id in the Simulate form
            longest = max(adapters.bullet_rows(), key=lambda r: len(r["id"]))["id"]
            await pilot.press("f4")
            await pilot.pause()
            f = app.screen.query_one("#sim-bullet", Field)
            f.set_value(longest)
            await pilot.pause()
            assert f.error is None and f.input.region.width > len(longest)
            # the fitted values of a diagnosis: whole, wrapped inside the table
            app.session_path = SESSION
            dg = app.get_screen("diagnose")
            dg.mark_stale()
            await pilot.press("f5")
            await pilot.pause()
            await pilot.press("ctrl+r")
            await pilot.pause()
            await app.workers.wait_for_complete()
            await pilot.pause()
            await pilot.pause()
            _footer_fits(app)
            t = dg.query_one("#dg-candidates", DataTable)
            rows = adapters.candidate_rows(dg.view.result)
            assert t.row_count == len(rows) > 3
            widths = sum(c.get_render_width(t) for c in t.columns.values())
            assert widths <= t.scrollable_content_region.width, (widths, t.scrollable_content_region)
            for k, (_eff, _rnd, _dbic, fit, _sel) in enumerate(rows):
                shown = str(t.get_row_at(k)[4])
                assert " ".join(shown.split()) == " ".join(fit.replace("; ", " ").split())   # nothing dropped
                assert "…" not in shown
    run(go())


def test_80x24_bullet_tables_fit():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            case = app.screen
            case.query_one("#case-tabs").active = "tab-projectile"
            await pilot.pause()
            for where in ("Projectile tab", "bullet picker"):
                if where == "bullet picker":
                    await pilot.press("ctrl+b")
                    await pilot.pause()
                t = app.screen.query_one("#bullet-table", DataTable)
                widths = sum(c.get_render_width(t) for c in t.columns.values())
                assert widths <= t.scrollable_content_region.width, (where, widths, t.scrollable_content_region)
                rows = adapters.bullet_rows()  # plus one heading row per group (small arms, artillery, rocket)
                assert t.row_count == len(rows) + len({r['category'] for r in rows})
                for r in range(t.row_count):       # every id and BC whole
                    row = [str(c) for c in t.get_row_at(r)]
                    assert all(len(c) <= col.content_width for c, col in zip(row, t.columns.values(),
                                                                               strict=True))
    run(go())


def test_80x24_solve_table_and_status_fit():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            await pilot.press("f3")
            await pilot.pause()
            screen = app.screen
            await type_into(pilot, screen.query_one("#solve-samples", Field), "300")
            await pilot.press("ctrl+r")
            await pilot.pause()
            await app.workers.wait_for_complete()
            await pilot.pause()
            await pilot.pause()
            _footer_fits(app)
            t = screen.query_one("#results", DataTable)
            assert t.row_count > 5
            widths = sum(c.get_render_width(t) for c in t.columns.values())
            assert widths <= t.scrollable_content_region.width
            st = screen.query_one("#solve-status", Static)
            text = str(st.render())
            lines = textwrap.wrap(text, st.content_region.width)
            assert text.startswith("done") and len(lines) <= st.content_region.height
    run(go())


# ------------------------------------------------------------------------------------------------------------
# plot axes are labelled correctly
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("size", [SMALL, (140, 45)])
def test_plot_axes_are_labelled_correctly(size):
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=size) as pilot:
            await pilot.pause()
            await pilot.press("f3")
            await pilot.pause()
            for pid, xlabel, ylabel in (("#plan", "East (m)", "North (m)"),
                                        ("#side", "back from first impact (m)", "Up (m)")):
                if size == SMALL:                                   # one view at a time: F6 shows the next
                    await pilot.press("f6")
                    await pilot.pause()
                plot = app.screen.query_one(pid)
                assert plot.region.width > 20
                plot.draw([{"x": [0, 10, 20], "y": [0, 5, 3], "kind": "line", "label": "a path"}])
                await pilot.pause()
                lines = [ln.rstrip() for ln in plot.render().plain.splitlines()]
                lines = [ln for ln in lines if ln.strip()]
                assert lines[0].strip() == f"↑ {ylabel}"                  # above the y axis
                assert xlabel in lines[-1] and ylabel not in lines[-1]   # under the x axis: its own label only
                assert sum(ylabel in ln for ln in lines) == 1
    run(go())


# ------------------------------------------------------------------------------------------------------------
# the TUI report carries the same SHA-256 list as the CLI report
# ------------------------------------------------------------------------------------------------------------
def _sha_lines(md: str) -> list[tuple[str, str]]:
    out = []
    for ln in md.splitlines():
        m = re.search(r"\b([0-9a-f]{64})\b", ln)
        if m:
            out.append((m.group(1), ln.replace(m.group(1), "").strip(" `|-:")))
    return out


def test_report_sha256_list_equals_the_cli_report(tmp_path):
    from reconstruct.cli import main
    cli_md = tmp_path / "cli.md"
    assert main(["solve", str(CASE), "--samples", "300", "--seed", "3", "--report", str(cli_md)]) == 0
    cli = _sha_lines(cli_md.read_text())
    assert len(cli) >= 2            # the case file and the bullet database file at least

    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            await pilot.press("f3")
            await pilot.pause()
            screen = app.screen
            await type_into(pilot, screen.query_one("#solve-samples", Field), "300")
            await type_into(pilot, screen.query_one("#solve-seed", Field), "3")
            await pilot.press("ctrl+r")
            await pilot.pause()
            await app.workers.wait_for_complete()
            await pilot.pause()
            return adapters.case_report(screen.result)
    tui = _sha_lines(run(go()))
    assert [h for h, _ in tui] == [h for h, _ in cli]
    assert tui == cli


def test_edited_case_report_lists_the_bullet_file_and_the_edited_document():
    from reconstruct.inputs.scene import load_case
    cli_inputs = load_case(CASE).inputs
    doc = adapters.read_doc(CASE)
    doc["case"]["title"] = "edited"
    res = adapters.solve_case(doc, samples=200, seed=1, source=str(CASE), base_dir=CASE.parent, edited=True)
    prov = adapters.case_provenance(res)
    shas = prov["inputs_sha256"]
    assert adapters.EDITED_DOC in shas and str(CASE) not in shas
    assert set(cli_inputs[1:]) <= set(shas)          # the bullet database file, as the CLI lists it


# ------------------------------------------------------------------------------------------------------------
# a broken file: its error stays on screen, never a default "complete" case in its place (M10, issue 15)
# ------------------------------------------------------------------------------------------------------------
ODD = {
    "broken-toml.toml": "x = [\n",
    "empty.toml": "",
    "model-int.toml": "launch = 5\nmodel = 3\n",          # a shot: AttributeError in the Simulate form once
    "case-int.toml": "case = 3\n",
    "evidence-int.toml": "evidence = 5\n",
    "shots-int.toml": "shots = 1\n",
}


@pytest.mark.parametrize("name", sorted(ODD))
def test_a_broken_file_shows_its_error_and_stays_on_it(tmp_path, name):
    p = tmp_path / name
    p.write_text(ODD[name])

    async def go():
        app = ReconstructApp(p)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            assert isinstance(app.screen, LoadError)
            msg = str(app.screen.query_one("#load-error-message", Static).render())
            assert str(p) in msg
            for key in ("f2", "f3", "f4", "f5", "tab", "f1"):     # the error stays until the user chooses
                await pilot.press(key)
                await pilot.pause()
                assert isinstance(app.screen, LoadError)
            if app.failed_open[2] == "case":
                assert "✓" not in status(app) and "not opened" in status(app)
            await pilot.press("escape")
            await pilot.pause()
            assert not isinstance(app.screen, LoadError)
            for key in ("f2", "f3", "f4", "f5"):                     # every screen still works
                await pilot.press(key)
                await pilot.pause()
        assert not app.return_code
    run(go())


def test_opening_a_broken_file_later_keeps_the_current_case(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[case\n")

    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            await pilot.press("ctrl+o")
            await pilot.pause()
            inp = app.screen.query_one("#path", Input)
            inp.focus()
            await pilot.press(*list(str(p)), "enter")
            await pilot.pause()
            await pilot.pause()
            assert isinstance(app.screen, LoadError) and "valid TOML" in app.screen.message
            await pilot.press("escape")
            await pilot.pause()
            assert app.doc_path == CASE and "✓ case is complete" in status(app)
        assert not app.return_code
    run(go())


def test_a_broken_bullet_database_is_a_message_not_a_crash(monkeypatch):
    from reconstruct.errors import InputError

    def broken():
        raise InputError("bullets_db/x.toml", "sources[0]", "a table with citation", "text")
    monkeypatch.setattr(adapters, "bullet_rows", broken)

    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            app.screen.query_one("#case-tabs").active = "tab-projectile"
            await pilot.pause()
            await pilot.press("ctrl+b")
            await pilot.pause()
            assert app.screen.query_one("#bullet-table", DataTable).row_count == 0
            assert any("sources[0]" in str(n.message) for n in app._notifications)
        assert not app.return_code
    run(go())


# ------------------------------------------------------------------------------------------------------------
# a list muzzle_velocity is refused as by the CLI (S15)
# ------------------------------------------------------------------------------------------------------------
def test_list_muzzle_velocity_is_refused_as_by_the_cli(tmp_path, capsys):
    from reconstruct.cli import main
    p = mv_list_case(tmp_path)
    assert main(["solve", str(p), "--samples", "200"]) == 2
    cli_err = capsys.readouterr().err
    assert "launch.muzzle_velocity" in cli_err

    async def go():
        app = ReconstructApp(p)
        async with app.run_test(size=SMALL) as pilot:
            await pilot.pause()
            assert isinstance(app.screen, LoadError)
            assert "launch.muzzle_velocity" in app.screen.message and "['790 m/s']" in app.screen.message
            assert " ".join(app.screen.message.split()) in " ".join(cli_err.split())
            await pilot.press("escape")
            await pilot.pause()
            assert app.doc_path is None and app.doc == adapters.new_case_doc()
    run(go())


# ------------------------------------------------------------------------------------------------------------
# no terminal: exit 2 with a message (M12); a TUI that cannot start: non-zero exit
# ------------------------------------------------------------------------------------------------------------
def test_no_terminal_says_so_and_exits_2():
    code = "import sys; from reconstruct.cli import main; sys.exit(main(['tui', sys.argv[1]]))"
    res = subprocess.run([sys.executable, "-c", code, str(CASE)], stdin=subprocess.DEVNULL, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2, res
    assert "needs a terminal" in res.stderr
    assert "\x1b" not in res.stdout and "\x1b" not in res.stderr     # no escape codes into the pipe
    res = subprocess.run([sys.executable, "-m", "reconstruct.tui.app", str(CASE)], stdin=subprocess.DEVNULL,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "needs a terminal" in res.stderr and "\x1b" not in res.stdout


def _tui_in_a_pty(stdin_tty: bool, keys: bytes = b"", wait_for: bytes = b"case is complete", timeout=90):
    """Run `python -m reconstruct.tui.app CASE` with stderr (where Textual draws) on a pseudo-terminal of 80×24,
    stdin on it too or not, stdout a pipe; type ``keys`` once ``wait_for`` has been drawn."""
    import fcntl
    import os
    import pty
    import struct
    import termios
    import threading
    import time
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "reconstruct.tui.app", str(CASE)],
                            stdin=slave if stdin_tty else subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=slave, start_new_session=True)
    os.close(slave)
    seen = bytearray()

    def drain():
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                return
            if not chunk:
                return
            seen.extend(chunk)
    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        if keys:
            end = time.monotonic() + timeout
            while wait_for not in bytes(seen) and time.monotonic() < end and proc.poll() is None:
                time.sleep(0.2)
            assert wait_for in bytes(seen), bytes(seen)[-2000:]
            os.write(master, keys)
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    return proc.returncode, out, bytes(seen)


def test_stdin_not_a_terminal_is_refused_even_with_a_terminal_to_draw_on():
    rc, out, seen = _tui_in_a_pty(stdin_tty=False)
    assert rc == 2 and b"stdin is not a terminal" in seen and out == b""


def test_in_a_terminal_it_starts_and_quits_with_exit_0():
    rc, out, seen = _tui_in_a_pty(stdin_tty=True, keys=b"\x11")          # ctrl+q
    assert rc == 0 and b"F2 Case" in seen
    assert out == b""                                                    # stdout stays free of escape codes


def test_a_tui_that_cannot_start_exits_70(monkeypatch, capsys):
    monkeypatch.setattr(ReconstructApp, "CSS_PATH", "no-such-stylesheet.tcss")
    assert tui_app.run(None, headless=True) == 70
    err = capsys.readouterr().err
    assert "StylesheetError" in err and "internal error" in err


def test_a_crash_at_startup_exits_70(monkeypatch, capsys):
    def boom(self):
        raise RuntimeError("boom at mount")
    monkeypatch.setattr(ReconstructApp, "on_mount", boom)
    assert tui_app.run(None, headless=True) == 70
    assert "boom at mount" in capsys.readouterr().err


def test_the_cli_passes_the_tui_exit_code_on(monkeypatch):
    from reconstruct.cli import main
    monkeypatch.setattr(tui_app, "needs_terminal", lambda: None)
    monkeypatch.setattr(tui_app, "run", lambda path: 70)
    assert main(["tui", str(CASE)]) == 70
    monkeypatch.setattr(tui_app, "run", lambda path: 0)
    assert main(["tui", str(CASE)]) == 0


def test_table_names_in_a_load_error_are_printed_literally(tmp_path):
    """A message naming [case] must show "[case]", not swallow it as Rich markup (the dialog and the status line)."""
    p = tmp_path / "only-evidence.toml"
    p.write_text("[[evidence]]\n")

    async def go():
        app = ReconstructApp(p)
        async with app.run_test(size=(160, 40)) as pilot:
            await pilot.pause()
            assert isinstance(app.screen, LoadError)
            assert "[case]" in str(app.screen.query_one("#load-error-message", Static).render())
            return status(app)   # the Case screen under the dialog says what was not opened
    text = run(go())
    assert "[case] table" in text and "a  table" not in text
