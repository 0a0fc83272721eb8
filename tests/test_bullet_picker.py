"""The bullet picker separates small arms from artillery and rockets (issue 9 item 6)."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.widgets import DataTable  # noqa: E402

from reconstruct.projectiles import bullets  # noqa: E402
from reconstruct.tui.app import ReconstructApp  # noqa: E402

CASE = Path(__file__).resolve().parents[1] / "cases" / "outdoor-rifle-wall-300m.toml"


@pytest.mark.parametrize("bid,expected", [("litz-308-175-smk-g7", "small arms"), ("m33-50bmg-ball", "small arms"),
                                          ("mccoy-105mm-m1-he", "artillery"), ("rocket-122mm-cargo", "rocket")])
def test_category_follows_diameter_and_kind(bid, expected):
    assert bullets.summary_row(bid)["category"] == expected


def test_picker_lists_small_arms_first_then_artillery_then_rockets():
    async def go():
        app = ReconstructApp(CASE)
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            await pilot.press("ctrl+b")
            await pilot.pause()
            t = app.screen.query_one("#bullet-table", DataTable)
            first = [t.get_row_at(i)[0] for i in range(t.row_count)]
            # Enter on a heading row selects nothing; the picker stays open
            t.focus()
            t.move_cursor(row=0)
            await pilot.press("enter")
            await pilot.pause()
            still_open = app.screen.query("#bullet-table") and app.doc.get("bullet") == "litz-308-175-smk-g7"
            return first, bool(still_open)
    first, still_open = asyncio.run(go())
    headings = [c for c in first if c.startswith("──")]
    assert headings == ["── small arms ──", "── artillery ──", "── rocket ──"]
    ids = [c for c in first if not c.startswith("──")]
    assert sorted(ids) == sorted(bullets.list_ids())
    group = {}
    current = None
    for c in first:
        if c.startswith("──"):
            current = c.strip("─ ")
        else:
            group[c] = current
    assert all(group[b] == bullets.summary_row(b)["category"] for b in ids)
    assert group["mccoy-105mm-m1-he"] == "artillery" and group["rocket-122mm-cargo"] == "rocket"
    assert still_open
