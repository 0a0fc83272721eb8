"""`reconstruct diagnose SESSION.toml [--json] [--rrd F] [--report F.md] [--model-file-out F]`.

The lead wires it into cli.py with ``cli_diagnose.register(app)``. With --json, stdout holds only the JSON
object; progress goes to stderr; bad input exits with code 2 and writes no output file.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from reconstruct.errors import InputError
from reconstruct.cli import common as cli_common
from reconstruct.cli.common import say_warning


def _err(msg: str):
    print(msg, file=sys.stderr, flush=True)


def run_diagnose(session_file: Path, *, json_out=False, rrd=None, report=None, model_file_out=None,
                 effects: Optional[str] = None, threshold: float = 10.0, no_loso: bool = False,
                 quiet: bool = False, command=None):
    """(the Diagnosis, whether an output took stdout)."""
    from reconstruct.output import report as rep  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.diagnosis.diagnose import diagnose  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.output.diagnose_report import markdown  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.diagnosis.model_file import dumps as model_dumps  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.inputs.observations import load_session  # deferred: heavy (the library and scipy load only for the command that runs)
    from reconstruct.diagnosis.diagnose import check_threshold  # deferred: heavy (the library and scipy load only for the command that runs)

    from reconstruct.output.outputs import OutputSet  # deferred: heavy (the library and scipy load only for the command that runs)

    check_threshold(threshold)      # nan, inf, 0, -1: refused before anything runs
    cli_common.announce_compiles()
    # all or nothing (outputs.py); from here on every file read counts as an input no output may replace
    with OutputSet("diagnose") as outs:
        ses = load_session(session_file)
        eff = [e.strip() for e in effects.split(",")] if effects else None
        if eff:
            from reconstruct.diagnosis.effects import CATALOGUE  # deferred: heavy (the library and scipy load only for the command that runs)
            for e in eff:
                if e not in CATALOGUE:
                    raise InputError("command line", "--effects", "effect names from " + ", ".join(CATALOGUE), e)
        # the session and its observations are loaded: the outputs are checked now, before any work
        outs.add_inputs(ses.inputs)
        if json_out:
            outs.claim_stdout("--json")
        outs.add("--report", report, text=True)
        outs.add("--rrd", rrd)
        outs.add("--model-file-out", model_file_out, text=True)
        say = (lambda m: None) if quiet else (lambda m: _err(m))
        res = diagnose(ses, effects=eff, threshold=threshold, loso=not no_loso, progress=say)
        # the inputs' plausible-but-unusual values (limits.py) first, then the verdict's own caveats
        res.warnings = list(getattr(ses, "warnings", [])) + list(res.warnings)
        res.provenance = rep.provenance(list(ses.inputs), seed=None, command=command, settings={
            "model": res.session.model, "integrator": "rk4", "dt_s": res.session.integration_step_s,
            "threshold_delta_bic": threshold, "effects": eff or "all", "leave_one_shot_out": not no_loso})
        text = markdown(res)
        if report is not None:
            outs.write_text("--report", text)
        if model_file_out is not None:
            outs.write_text("--model-file-out", model_dumps(res))
        if rrd is not None:
            from reconstruct.output.recording_diagnose import write_diagnosis  # deferred: heavy (the library and scipy load only for the command that runs)
            outs.write_with("--rrd", lambda tmp: write_diagnosis(tmp, res, text, atomic=False),
                            isolated=True)   # rerun's writer can block on a full disk: a child, time-limited
        outs.commit()
        stdout_taken = outs.uses_stdout   # `--report -`: the command prints nothing else on stdout
    return res, stdout_taken


def register(app: typer.Typer) -> None:
    @app.command("diagnose")
    def diagnose_cmd(
        session_file: Path = typer.Argument(..., help="SESSION.toml (docs/diagnose.md)"),
        json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout"),
        rrd: Optional[Path] = typer.Option(None, "--rrd", help="write a rerun recording of the residuals"),
        report: Optional[Path] = typer.Option(None, "--report", help="write the Markdown report"),
        model_file_out: Optional[Path] = typer.Option(None, "--model-file-out", help="write the extended model (TOML)"),
        effects: Optional[str] = typer.Option(None, "--effects", help="comma-separated effect names to try (default all)"),
        threshold: float = typer.Option(10.0, "--threshold", help="BIC decrease needed to accept an effect"),
        no_loso: bool = typer.Option(False, "--no-held-out", help="skip the leave-one-shot-out gain"),
    ):
        """Confront the model with measured data: what it gets wrong, the named cause, the extended model, the gain."""
        from reconstruct.output import report as rep  # deferred: heavy (the library and scipy load only for the command that runs)
        from reconstruct.diagnosis.diagnose import to_json  # deferred: heavy (the library and scipy load only for the command that runs)
        from reconstruct.output.diagnose_report import markdown  # deferred: heavy (the library and scipy load only for the command that runs)
        try:
            res, stdout_taken = run_diagnose(session_file, json_out=json_out, rrd=rrd, report=report,
                                             model_file_out=model_file_out, effects=effects, threshold=threshold,
                                             no_loso=no_loso, command=sys.argv)
        except (InputError, ValueError, KeyError) as exc:
            cli_common.fail(exc, cli_common.EXIT_INPUT, json_out=json_out)  # with --json also the error object
        for w in res.warnings:     # the verdict's caveats also reach a reader of stderr
            say_warning(w)
        if json_out:
            print(rep.dumps(to_json(res)))
            return
        if not stdout_taken:
            print(markdown(res))
