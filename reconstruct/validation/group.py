"""A validation group (a published table's rows compared with ours, its assumptions and tolerance) and the console
table that prints groups; shared by validate and the per-seed modules."""

from __future__ import annotations

from dataclasses import dataclass, field
from rich.table import Table


@dataclass
class Group:
    name: str
    title: str
    assumptions: list[str]
    tolerance: str
    rows: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, quantity, paper, ours, unit="", rel_tol=None, abs_tol=None, note=""):
        diff = None if ours is None or paper is None else ours - paper
        pct = None if diff is None or paper == 0 else 100.0 * diff / abs(paper)
        ok = diff is not None and (
            (rel_tol is not None and abs(diff) <= rel_tol * abs(paper)) or (abs_tol is not None and abs(diff) <= abs_tol))
        status = "reproduced" if ok else "not reproduced"
        if paper is None:
            status = "not compared"  # ours shown for information; the paper states no value
        self.rows.append({"quantity": quantity, "paper": paper, "ours": ours, "unit": unit, "diff": diff,
                          "diff_pct": pct, "status": status, "note": note})

    def to_json(self):
        n_ok = sum(r["status"] == "reproduced" for r in self.rows)
        n_cmp = sum(r["status"] != "not compared" for r in self.rows)
        return {"name": self.name, "title": self.title, "assumptions": self.assumptions, "tolerance": self.tolerance,
                "reproduced": n_ok, "compared": n_cmp, "rows": self.rows, "notes": self.notes}


def print_results(results: list[dict], console) -> None:
    """One table per group; long notes become numbered footnotes so the table fits 80 columns."""
    for g in results:
        t = Table(title=f"{g['name']}: {g['title']} — {g['reproduced']}/{g['compared']} reproduced",
                  title_justify="left", pad_edge=False)
        has_full = any("full" in r for r in g["rows"])
        cols = ("quantity", "unit", "paper", "ours", "diff", "%", "status") + (("full model",) if has_full else ())
        for c in cols:
            t.add_column(c, justify="right" if c in ("paper", "ours", "diff", "%", "full model") else "left", overflow="fold")
        fmt = lambda v: "—" if v is None else f"{v:.5g}"
        notes: list[str] = []
        for r in g["rows"]:
            diff = "—" if r["diff"] is None else f"{r['diff']:+.3g}"
            pct = "" if r["diff_pct"] is None else f"{r['diff_pct']:+.2f}"
            status = {"reproduced": "ok", "not compared": "info"}.get(r["status"], "[bold red]MISS[/]")
            note = r.get("note") or ""
            if note and len(note) > 14:
                if note not in notes:
                    notes.append(note)
                status += f" [{notes.index(note) + 1}]"
            elif note:
                status += f" {note}"
            paper = r.get("paper_text") or fmt(r["paper"])
            cells = [r["quantity"], r["unit"], paper, fmt(r["ours"]), diff, pct, status]
            if has_full:
                cells.append(fmt(r.get("full")))
            t.add_row(*cells)
        console.print(t)
        if has_full:
            console.print("  ours = under the paper's own assumptions; full model = our full physics for the same shot",
                          highlight=False)
        for i, n in enumerate(notes, 1):
            console.print(f"  [{i}] {n}", highlight=False, markup=False)
        if "diagnosis" in g:
            d = g["diagnosis"]
            if d["selected"] is None:
                console.print(f"  diagnosis: {d['conclusion']}", highlight=False)
            else:
                names = ", ".join(d["selected"]) or "none"
                console.print(f"  [bold]diagnosis[/] of {d['source']}: {names} — {d['conclusion']}", highlight=False)
        for a in g["assumptions"]:
            console.print(f"  assumption: {a}", highlight=False)
        console.print(f"  tolerance: {g['tolerance']}", highlight=False)
        for n in g["notes"]:
            console.print(f"  note: {n}", highlight=False)
        console.print()
