"""A validation group (a published table's rows compared with ours, its assumptions and tolerance) and the console
table that prints groups; shared by validate and the per-seed modules.

Results are dataclasses (`Row`, `GroupDiagnosis`, `Group`); `to_json()` turns them into the documented
`validate --json` objects at the edge (the key order and the optional members are part of that format)."""

from __future__ import annotations

from dataclasses import dataclass, field
from rich.table import Table

REPRODUCED, NOT_REPRODUCED, NOT_COMPARED = "reproduced", "not reproduced", "not compared"


@dataclass
class Row:
    """One published value against ours. ``status`` is REPRODUCED (within the group's tolerance), NOT_REPRODUCED,
    or NOT_COMPARED (the paper states no number: ours shown for information)."""
    quantity: str
    paper: float | None
    ours: float | None
    unit: str
    diff: float | None
    diff_pct: float | None
    status: str
    note: str
    full: float | None = None        # our full physics for the same shot, beside the paper's assumptions
    paper_text: str | None = None    # a quoted value that is not one number ("1190 / 6.7 / 350")

    def to_json(self) -> dict:
        out = {"quantity": self.quantity, "paper": self.paper, "ours": self.ours, "unit": self.unit, "diff": self.diff,
               "diff_pct": self.diff_pct, "status": self.status, "note": self.note}
        if self.full is not None:
            out["full"] = self.full
        if self.paper_text is not None:
            out["paper_text"] = self.paper_text
        return out


@dataclass
class GroupDiagnosis:
    """What the diagnosis said about a group it could not reproduce; ``selected`` is None when the group was not
    passed to the diagnosis (``conclusion`` then says why), else the effects it named."""
    source: str | None
    selected: list[str] | None
    conclusion: str

    def to_json(self) -> dict:
        return {"source": self.source, "selected": self.selected, "conclusion": self.conclusion}


@dataclass
class Group:
    name: str
    title: str
    assumptions: list[str]
    tolerance: str
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    diagnosis: GroupDiagnosis | None = None

    def add(self, quantity, paper, ours, unit="", rel_tol=None, abs_tol=None, note="", *, status=None, full=None,
            paper_text=None) -> Row:
        """Compare ``paper`` with ``ours`` within ``rel_tol`` (relative) or ``abs_tol``; ``status`` overrides the
        verdict where a group judges by its own rule (an angular allowance, a side-by-side row)."""
        diff = None if ours is None or paper is None else ours - paper
        pct = None if diff is None or paper == 0 else 100.0 * diff / abs(paper)
        ok = diff is not None and (
            (rel_tol is not None and abs(diff) <= rel_tol * abs(paper)) or (abs_tol is not None and abs(diff) <= abs_tol))
        verdict = REPRODUCED if ok else NOT_REPRODUCED
        if paper is None:
            verdict = NOT_COMPARED
        row = Row(quantity, paper, ours, unit, diff, pct, verdict if status is None else status, note, full, paper_text)
        self.rows.append(row)
        return row

    @property
    def reproduced(self) -> int:
        return sum(r.status == REPRODUCED for r in self.rows)

    @property
    def compared(self) -> int:
        return sum(r.status != NOT_COMPARED for r in self.rows)

    def to_json(self) -> dict:
        out = {"name": self.name, "title": self.title, "assumptions": self.assumptions, "tolerance": self.tolerance,
               "reproduced": self.reproduced, "compared": self.compared, "rows": [r.to_json() for r in self.rows],
               "notes": self.notes}
        if self.diagnosis is not None:
            out["diagnosis"] = self.diagnosis.to_json()
        return out


def print_results(results: list[Group], console) -> None:
    """One table per group; long notes become numbered footnotes so the table fits 80 columns."""
    for g in results:
        t = Table(title=f"{g.name}: {g.title} — {g.reproduced}/{g.compared} reproduced",
                  title_justify="left", pad_edge=False)
        has_full = any(r.full is not None for r in g.rows)
        cols = ("quantity", "unit", "paper", "ours", "diff", "%", "status") + (("full model",) if has_full else ())
        for c in cols:
            t.add_column(c, justify="right" if c in ("paper", "ours", "diff", "%", "full model") else "left", overflow="fold")
        fmt = lambda v: "—" if v is None else f"{v:.5g}"
        notes: list[str] = []
        for r in g.rows:
            diff = "—" if r.diff is None else f"{r.diff:+.3g}"
            pct = "" if r.diff_pct is None else f"{r.diff_pct:+.2f}"
            status = {REPRODUCED: "ok", NOT_COMPARED: "info"}.get(r.status, "[bold red]MISS[/]")
            note = r.note or ""
            if note and len(note) > 14:
                if note not in notes:
                    notes.append(note)
                status += f" [{notes.index(note) + 1}]"
            elif note:
                status += f" {note}"
            paper = r.paper_text or fmt(r.paper)
            cells = [r.quantity, r.unit, paper, fmt(r.ours), diff, pct, status]
            if has_full:
                cells.append(fmt(r.full))
            t.add_row(*cells)
        console.print(t)
        if has_full:
            console.print("  ours = under the paper's own assumptions; full model = our full physics for the same shot",
                          highlight=False)
        for i, n in enumerate(notes, 1):
            console.print(f"  [{i}] {n}", highlight=False, markup=False)
        if g.diagnosis is not None:
            d = g.diagnosis
            if d.selected is None:
                console.print(f"  diagnosis: {d.conclusion}", highlight=False)
            else:
                names = ", ".join(d.selected) or "none"
                console.print(f"  [bold]diagnosis[/] of {d.source}: {names} — {d.conclusion}", highlight=False)
        for a in g.assumptions:
            console.print(f"  assumption: {a}", highlight=False)
        console.print(f"  tolerance: {g.tolerance}", highlight=False)
        for n in g.notes:
            console.print(f"  note: {n}", highlight=False)
        console.print()
