#!/usr/bin/env bash
# Smoke test of an INSTALLED reconstruct (a wheel in its own venv), run from a scratch directory outside the
# checkout, as a user would run it (issue 9 item 2).  Usage: tests/smoke_installed.sh VENV CHECKOUT
# Fails (non-zero) at the first step that does not behave as the README says.
set -euo pipefail
VENV=$(cd "$1" && pwd)
CHECKOUT=$(cd "$2" && pwd)
RC="$VENV/bin/reconstruct"
PY="$VENV/bin/python"
export CI=true
WORK=$(mktemp -d /tmp/reconstruct-smoke.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
step() { echo "smoke: $*" >&2; }

step "the package is the installed one, not the checkout"
"$PY" - "$VENV" "$CHECKOUT" <<'PY'
import sys, reconstruct
from pathlib import Path
f = Path(reconstruct.__file__).resolve()
venv, checkout = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
assert venv in f.parents, f"reconstruct imported from {f}, not from {venv}"
assert checkout not in f.parents, f"reconstruct imported from the checkout: {f}"
PY

step "bullets list --json has every shipped bullet"
shipped=$(ls "$CHECKOUT"/bullets_db/*.toml | wc -l)
"$RC" bullets list --json > bullets.json
"$PY" - "$shipped" <<'PY'
import json, sys
rows = json.load(open("bullets.json"))
want = int(sys.argv[1])
assert len(rows) == want, f"bullets list --json: {len(rows)} bullets, the wheel should carry {want}"
assert all("site-packages" in r["file"] for r in rows), "a bullet file outside the installed package"
PY
"$RC" bullets list > /dev/null
"$RC" bullets show B2 > /dev/null
"$RC" bullets check > /dev/null

step "a missing user database is an error (exit 2), not '0 bullets'"
set +e; "$RC" --bullets-db "$WORK/no-such-folder" bullets list > /dev/null 2>&1; code=$?; set -e
[ "$code" -eq 2 ] || { echo "smoke: --bullets-db of a missing folder exited $code, expected 2" >&2; exit 1; }

step "reconstruct examples copies the cases and sessions; a second copy is refused"
"$RC" examples ex > /dev/null
[ -f ex/outdoor-rifle-wall-300m.toml ] && [ -f ex/sessions/radar_308_crosswind.csv ] && [ -f ex/data/terrain_tilted_plane.csv ]
set +e; "$RC" examples ex > /dev/null 2>&1; code=$?; set -e
[ "$code" -eq 2 ] || { echo "smoke: examples over existing files exited $code, expected 2" >&2; exit 1; }

step "solve of a copied example case: status ok"
"$RC" solve ex/outdoor-rifle-wall-300m.toml --samples 2000 --json > solve.json
"$PY" -c "import json; d = json.load(open('solve.json')); assert d['status'] == 'ok', d['status']"

step "solve writes a self-contained HTML report and its figures (matplotlib from the wheel's dependencies)"
"$RC" solve ex/outdoor-rifle-wall-300m.toml --samples 2000 --report x.html --figures figs > /dev/null
[ -s x.html ] && [ -s figs/plan.png ] && [ -s figs/plan.svg ] && [ -s figs/side.png ] && [ -s figs/side.svg ]

step "diagnose of a copied session"
"$RC" diagnose ex/sessions/radar_308_crosswind.toml --json > diagnose.json
"$PY" -c "import json; d = json.load(open('diagnose.json')); assert 'selected' in d, sorted(d)"

step "validate --only one group (reference data from the package)"
"$RC" validate --only peer-gehtsoft-g1_nowind > validate.txt

step "simulate of a copied shot"
"$RC" simulate ex/shot_308_175gr.toml --json > simulate.json

step "the TUI starts headless (Textual pilot) with its stylesheet and quits"
"$PY" - <<'PY'
import asyncio
from reconstruct.tui.app import ReconstructApp

async def main():
    app = ReconstructApp("ex/outdoor-rifle-wall-300m.toml")
    async with app.run_test(size=(100, 32)) as pilot:
        await pilot.pause()
        assert app.screen is not None
        await pilot.press("ctrl+q")
        await pilot.pause()

asyncio.run(main())
PY
step "all passed"
