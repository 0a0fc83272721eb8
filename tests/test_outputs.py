"""How commands write their outputs (issue 15 items 1-2, issue 16 items 4-5; docs/formats.md "Outputs").

Inputs are never replaced (same path, symlink, hard link; refused before any work); two outputs never share a file;
special files are refused, not replaced; permissions are kept; `-` is stdout for text outputs; a failure or an
interrupt in the write phase leaves nothing new (no partial set, no temporaries); disk full and read-only folders give
one line and exit 2, never a hang.
"""

from __future__ import annotations

import errno
import hashlib
import os
import shutil
import signal
import stat
import subprocess
import textwrap
import time
from pathlib import Path

import pytest

from reconstruct import cli

from reconstruct.output import outputs

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
PY = ROOT / ".venv" / "bin" / "python"
RECON = ROOT / ".venv" / "bin" / "reconstruct"
SHOT = "shot_308_175gr.toml"
CASE = "outdoor-rifle-wall-300m.toml"
SESSION = "radar_308_crosswind.toml"
OBS = "radar_308_crosswind.csv"
FAST = ["--samples", "2000"]


def sha(p) -> str:
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def leftovers(folder) -> list[str]:
    """Temporaries an OutputSet might leave (.name.XXXX.tmp…, backups .orig)."""
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith(".") and ".tmp" in p.name)


@pytest.fixture(autouse=True)
def _keep_sigterm():
    """cli.main installs SIGTERM and SIGINT handlers; give pytest its own back. Each test starts with Python's own
    SIGINT handler, also when the run inherited SIGINT ignored (started in the background of a shell)."""
    old = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGTERM, old[0])
    signal.signal(signal.SIGINT, old[1])


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A copy of the example files in tmp_path (never the checkout's own), as the working directory."""
    shutil.copy(CASES / SHOT, tmp_path / SHOT)
    shutil.copy(CASES / CASE, tmp_path / CASE)
    shutil.copy(CASES / "sessions" / SESSION, tmp_path / SESSION)
    shutil.copy(CASES / "sessions" / OBS, tmp_path / OBS)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def no_work(monkeypatch):
    """The computation of every command fails the test if it starts (refusals come before any work)."""
    def refuse(*a, **k):
        raise AssertionError("work started before the outputs were checked")
    import reconstruct.diagnosis.diagnose
    import reconstruct.firing.firing_table
    import reconstruct.inverse
    import reconstruct.flight.simulate
    monkeypatch.setattr(reconstruct.inverse, "solve", refuse)
    monkeypatch.setattr(reconstruct.flight.simulate, "simulate", refuse)
    monkeypatch.setattr(reconstruct.diagnosis.diagnose, "diagnose", refuse)
    monkeypatch.setattr(reconstruct.firing.firing_table, "compute", refuse)


def run(*args) -> int:
    return cli.main([str(a) for a in args])


# ---------------------------------------------------------------------------------------------------------------
# inputs are sacred: every command, every output option, same path / symlink / hard link
# ---------------------------------------------------------------------------------------------------------------
COMMANDS = [  # (command line before the output option, the input file, the option)
    (["simulate", SHOT], SHOT, "--csv"),
    (["simulate", SHOT], SHOT, "--rrd"),
    (["solve", CASE, *FAST], CASE, "--report"),
    (["solve", CASE, *FAST], CASE, "--rrd"),
    (["solve", CASE, *FAST], CASE, "--samples-out"),
    (["diagnose", SESSION, "--no-held-out"], SESSION, "--report"),
    (["diagnose", SESSION, "--no-held-out"], SESSION, "--rrd"),
    (["diagnose", SESSION, "--no-held-out"], SESSION, "--model-file-out"),
    (["diagnose", SESSION, "--no-held-out"], OBS, "--report"),
    (["diagnose", SESSION, "--no-held-out"], OBS, "--rrd"),
    (["diagnose", SESSION, "--no-held-out"], OBS, "--model-file-out"),
    (["firing-table", SHOT], SHOT, "--csv"),
]


def _alias(work, target: str, how: str) -> str:
    if how == "same":
        return target
    alias = work / f"alias-{how}.out"
    (os.symlink if how == "symlink" else os.link)(work / target, alias)
    return alias.name


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink"])
@pytest.mark.parametrize("argv,victim,flag", COMMANDS, ids=[f"{c[0][0]}-{c[2]}-{c[1]}" for c in COMMANDS])
def test_an_input_is_refused_as_an_output(work, no_work, capsys, argv, victim, flag, how):
    before = {p.name: sha(p) for p in work.iterdir() if p.is_file()}
    path = _alias(work, victim, how)
    assert run(*argv, flag, path) == 2
    err = capsys.readouterr().err
    assert flag in err and "not one of the inputs" in err and path in err
    assert {p.name: sha(p) for p in work.iterdir() if p.is_file() and not p.is_symlink()
            if p.name in before} == before
    assert leftovers(work) == []


def test_a_terrain_file_is_an_input_of_solve(work, no_work, capsys):
    shutil.copy(CASES / "data" / "terrain_tilted_plane.csv", work / "terrain.csv")
    text = (work / CASE).read_text()
    assert 'ground_height = "' in text
    lines = [ln for ln in text.splitlines() if not ln.startswith(("ground_height", "ground_slope"))]
    i = lines.index("[constraints]")
    lines.insert(i + 1, 'terrain = "terrain.csv"')
    (work / "t.toml").write_text("\n".join(lines) + "\n")
    h = sha(work / "terrain.csv")
    for flag in ("--report", "--rrd", "--samples-out"):
        assert run("solve", "t.toml", *FAST, flag, "terrain.csv") == 2
        err = capsys.readouterr().err
        assert "terrain grid" in err and flag in err
    assert sha(work / "terrain.csv") == h


def test_a_bullet_file_of_a_user_database_is_an_input(work, no_work, capsys, monkeypatch):
    from reconstruct.projectiles import bullets
    db = work / "mydb"
    db.mkdir()
    src = bullets.entry_path("litz-308-175-smk-g7").read_text()
    text = src.replace('id = "litz-308-175-smk-g7"', 'id = "test-output-308"')
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("aliases")) + "\n"
    (db / "test-output-308.toml").write_text(text)
    monkeypatch.setenv(bullets.ENV_VAR, str(db))
    case = (work / CASE).read_text().replace('bullet = "litz-308-175-smk-g7"', 'bullet = "test-output-308"')
    assert 'bullet = "test-output-308"' in case
    (work / "c.toml").write_text(case)
    h = sha(db / "test-output-308.toml")
    assert run("solve", "c.toml", *FAST, "--samples-out", db / "test-output-308.toml") == 2
    assert "not one of the inputs" in capsys.readouterr().err
    assert sha(db / "test-output-308.toml") == h


def test_a_cd_file_is_an_input_and_in_the_provenance(work, capsys):
    (work / "cd.csv").write_text("mach,cd\n0.0,0.30\n1.0,0.45\n2.0,0.35\n3.0,0.30\n")
    text = (work / SHOT).read_text().replace("bc = 0.243\n", 'cd_file = "cd.csv"\n').replace('drag_function = "G7"\n', "")
    (work / "s.toml").write_text(text)
    h = sha(work / "cd.csv")
    assert run("simulate", "s.toml", "--csv", "cd.csv") == 2
    assert "drag table" in capsys.readouterr().err
    assert sha(work / "cd.csv") == h
    assert run("simulate", "s.toml", "--json") == 0
    import json
    prov = json.loads(capsys.readouterr().out)["provenance"]["inputs_sha256"]
    assert any(k.endswith("cd.csv") and v == h for k, v in prov.items())


def test_the_model_file_is_an_input_of_simulate(work, no_work, capsys):
    (work / "m.toml").write_text("format = 1\n")
    h = sha(work / "m.toml")
    assert run("simulate", SHOT, "--model-file", "m.toml", "--csv", "m.toml") == 2
    assert "model file" in capsys.readouterr().err
    assert sha(work / "m.toml") == h


# ---------------------------------------------------------------------------------------------------------------
# output targets: one file per option, regular files only, folders that exist
# ---------------------------------------------------------------------------------------------------------------
def test_two_outputs_cannot_share_a_file(work, no_work, capsys):
    assert run("solve", CASE, *FAST, "--report", "x", "--samples-out", "x") == 2
    assert "two outputs cannot share one file" in capsys.readouterr().err
    assert not (work / "x").exists()
    (work / "a.md").write_text("old")
    os.symlink("a.md", work / "b.md")
    assert run("solve", CASE, *FAST, "--report", "a.md", "--samples-out", "b.md") == 2
    assert "--report" in capsys.readouterr().err
    assert (work / "a.md").read_text() == "old"
    assert run("simulate", SHOT, "--csv", "same.out", "--rrd", "same.out") == 2
    assert run("diagnose", SESSION, "--report", "r", "--model-file-out", "./r") == 2


@pytest.mark.parametrize("argv,flag", [(["simulate", SHOT], "--csv"), (["simulate", SHOT], "--rrd"),
                                       (["solve", CASE, *FAST], "--report"), (["solve", CASE, *FAST], "--rrd"),
                                       (["diagnose", SESSION], "--model-file-out"),
                                       (["firing-table", SHOT], "--csv")])
def test_a_character_device_is_refused_and_not_replaced(work, no_work, capsys, argv, flag):
    before = os.stat("/dev/null")
    assert run(*argv, flag, "/dev/null") == 2
    assert "character device" in capsys.readouterr().err
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev and after.st_ino == before.st_ino
    assert leftovers("/dev") == []


def test_a_fifo_a_folder_and_a_missing_folder_are_refused(work, no_work, capsys):
    os.mkfifo(work / "pipe")
    assert run("solve", CASE, *FAST, "--report", "pipe") == 2
    assert "FIFO" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(work / "pipe").st_mode)
    (work / "d").mkdir()
    assert run("firing-table", SHOT, "--csv", "d") == 2
    assert "directory" in capsys.readouterr().err
    assert run("simulate", SHOT, "--rrd", "nope/x.rrd") == 2
    assert "existing folder" in capsys.readouterr().err


def test_permissions_are_kept_on_overwrite_and_new_files_get_the_umask(work, capsys):
    old_mask = os.umask(0o022)
    try:
        for name in ("r.md", "s.csv", "r.rrd"):
            (work / name).write_text("old")
            os.chmod(work / name, 0o640)
        assert run("solve", CASE, *FAST, "--report", "r.md", "--samples-out", "s.csv", "--rrd", "r.rrd",
                   "--json") == 0
        for name in ("r.md", "s.csv", "r.rrd"):
            assert stat.S_IMODE(os.stat(work / name).st_mode) == 0o640, name
            assert (work / name).read_bytes() != b"old"
        assert (work / "r.md").read_text().startswith("# ")
        assert run("simulate", SHOT, "--csv", "new.csv") == 0
        assert stat.S_IMODE(os.stat(work / "new.csv").st_mode) == 0o644
    finally:
        os.umask(old_mask)
    assert leftovers(work) == []


def test_a_symlinked_output_replaces_the_file_it_points_to_and_keeps_the_link(work, capsys):
    (work / "real.csv").write_text("old")
    os.symlink("real.csv", work / "link.csv")
    assert run("simulate", SHOT, "--csv", "link.csv") == 0
    assert (work / "link.csv").is_symlink()
    assert (work / "real.csv").read_text().startswith("t_s,x_m")


def test_dash_is_stdout_for_text_outputs_only(work, no_work, capsys):
    assert run("solve", CASE, *FAST, "--rrd", "-") == 2
    assert "only for text outputs" in capsys.readouterr().err
    assert run("solve", CASE, *FAST, "--report", "-", "--json") == 2
    assert "stdout is already used by --json" in capsys.readouterr().err
    assert run("solve", CASE, *FAST, "--report", "-", "--samples-out", "-") == 2
    assert "stdout is already used by --report" in capsys.readouterr().err
    assert not (work / "-").exists()


def test_dash_report_goes_to_stdout_alone(work, capsys):
    assert run("solve", CASE, *FAST, "--report", "-", "--samples-out", "s.csv") == 0
    out = capsys.readouterr().out
    assert out.startswith("# Shooting reconstruction")
    assert "Shooter (muzzle), scene frame ENU" not in out      # the console summary is not mixed in
    assert not (work / "-").exists() and (work / "s.csv").exists()
    assert run("simulate", SHOT, "--csv", "-") == 0
    assert capsys.readouterr().out.startswith("t_s,x_m,y_m,z_m,v_mps,mach\r\n")   # csv module's line ends


# ---------------------------------------------------------------------------------------------------------------
# all or nothing
# ---------------------------------------------------------------------------------------------------------------
def test_a_failing_second_write_leaves_nothing_new(work, capsys, monkeypatch):
    (work / "r.md").write_text("previous report")
    real = outputs._write_all
    calls = []

    def second_fails(fd, data):
        calls.append(len(data))
        if len(calls) == 2:
            os.write(fd, data[:100])   # a partial temporary, as a real full disk leaves one
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd, data)

    monkeypatch.setattr(outputs, "_write_all", second_fails)
    assert run("solve", CASE, *FAST, "--report", "r.md", "--samples-out", "s.csv") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "No space left on device (ENOSPC)" in err and "--samples-out s.csv" in err and "not written" in err
    assert (work / "r.md").read_text() == "previous report"
    assert not (work / "s.csv").exists()
    assert leftovers(work) == []


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EIO])
def test_every_write_error_is_one_line_and_exit_2(work, capsys, monkeypatch, code):
    def fails(fd, data):
        raise OSError(code, os.strerror(code))
    monkeypatch.setattr(outputs, "_write_all", fails)
    assert run("simulate", SHOT, "--csv", "x.csv", "--json") == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and f"({errno.errorcode[code]})" in lines[0] and "cannot write --csv x.csv" in lines[0]
    assert '"error"' in cap.out and '"exit_code": 2' in cap.out      # --json: the error object, no result
    assert not (work / "x.csv").exists() and leftovers(work) == []


def test_a_temporary_that_cannot_be_created_is_one_line(work, capsys, monkeypatch):
    import tempfile

    def erofs(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))
    monkeypatch.setattr(tempfile, "mkstemp", erofs)
    assert run("firing-table", SHOT, "--csv", "ft.csv") == 2
    assert "Read-only file system (EROFS)" in capsys.readouterr().err
    assert not (work / "ft.csv").exists()


def test_a_failing_rename_in_the_commit_is_undone(work, capsys, monkeypatch):
    (work / "r.md").write_text("previous report")
    real = os.replace
    calls = []

    def second_fails(src, dst):
        if ".tmp" in str(src) and not str(src).endswith(".orig"):
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(errno.EIO, os.strerror(errno.EIO))
        return real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", second_fails)
    assert run("solve", CASE, *FAST, "--report", "r.md", "--samples-out", "s.csv", "--json") == 2
    assert "Input/output error (EIO)" in capsys.readouterr().err
    assert (work / "r.md").read_text() == "previous report"     # the first rename was undone
    assert not (work / "s.csv").exists()
    assert leftovers(work) == []


def test_a_failing_recording_leaves_nothing_new(work, capsys, monkeypatch):
    from reconstruct.output import recording

    def broken(path, *a, **k):
        Path(path).write_bytes(b"partial")
        raise outputs.WriteFailed("rerun could not write the recording (simulated)")

    monkeypatch.setattr(recording, "write_trajectories", broken)
    assert run("simulate", SHOT, "--csv", "p.csv", "--rrd", "p.rrd") == 2
    err = capsys.readouterr().err
    assert "cannot write --rrd p.rrd: rerun could not write the recording (simulated)" in err
    assert not (work / "p.csv").exists() and not (work / "p.rrd").exists()
    assert leftovers(work) == []


# ---------------------------------------------------------------------------------------------------------------
# interrupts in the write phase (a subprocess whose writer pauses; the signal comes while it waits)
# ---------------------------------------------------------------------------------------------------------------
SLOW_TEXT = textwrap.dedent("""
    import os, sys, time
    from reconstruct import cli
    from reconstruct.output import outputs
    real, calls = outputs._write_all, []
    def slow(fd, data):            # the second output: half written, then a pause in which the signal comes
        calls.append(1)
        if len(calls) == 2:
            os.write(fd, data[: len(data) // 2])
            open(os.environ["MARK"], "w").close()
            time.sleep(120)
        real(fd, data)
    outputs._write_all = slow
    sys.exit(cli.main(sys.argv[1:]))
""")

SLOW_RRD = textwrap.dedent("""
    import os, sys, time
    import reconstruct.output.recording_case as rc
    from reconstruct import cli
    def slow(path, *a, **k):       # runs in the forked writer: some bytes, then a pause
        with open(path, "wb") as fh:
            fh.write(b"x" * 100000)
        open(os.environ["MARK"], "w").close()
        time.sleep(120)
    rc.write_case_recording = slow
    sys.exit(cli.main(sys.argv[1:]))
""")


def _interrupt(work, script, sig, args):
    mark = work / "writing"
    env = dict(os.environ, MARK=str(mark), CI="true")
    # the child gets SIGINT's default even when this run inherited it ignored (a test run started in the background
    # of a non-interactive shell ignores SIGINT, and the CLI keeps an ignored SIGINT ignored, as nohup asks)
    p = subprocess.Popen([str(PY), "-c", script, *args], cwd=work, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        t0 = time.monotonic()
        while not mark.exists():
            assert p.poll() is None, p.communicate()
            assert time.monotonic() - t0 < 120, "the write phase was never reached"
            time.sleep(0.05)
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    return p.returncode, err


@pytest.mark.parametrize("sig,code,word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")])
def test_a_signal_while_writing_leaves_nothing(work, sig, code, word):
    (work / "r.md").write_text("previous report")
    rc, err = _interrupt(work, SLOW_TEXT, sig, ["solve", CASE, *FAST, "--report", "r.md", "--samples-out", "s.csv"])
    assert rc == code, err
    assert f"{word}, nothing written" in err
    assert (work / "r.md").read_text() == "previous report"
    assert not (work / "s.csv").exists()
    assert leftovers(work) == []


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_while_the_recording_is_written_leaves_nothing(work, sig, code):
    rc, err = _interrupt(work, SLOW_RRD, sig, ["solve", CASE, *FAST, "--report", "r.md", "--rrd", "r.rrd"])
    assert rc == code, err
    assert "nothing written" in err
    assert not (work / "r.md").exists() and not (work / "r.rrd").exists()
    assert leftovers(work) == []


def test_an_interrupt_after_the_commit_says_what_was_written(monkeypatch, capsys, work):
    import reconstruct.cli.solve as cs

    def interrupted(*a, **k):     # Ctrl-C while the summary prints: the outputs are already complete
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)
    assert run("simulate", SHOT, "--csv", "done.csv", "--json") == 0
    capsys.readouterr()
    monkeypatch.setattr(cs, "_print", interrupted)
    assert run("solve", CASE, *FAST, "--report", "late.md") == 130
    assert "interrupted, after all outputs were written" in capsys.readouterr().err
    assert (work / "late.md").exists()


# ---------------------------------------------------------------------------------------------------------------
# full disks, read-only folders, hung writers
# ---------------------------------------------------------------------------------------------------------------
def _tmpfs(path: Path, *opts: str):
    path.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root; the ENOSPC paths are covered by the monkeypatched tests")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(opts), "tmpfs", str(path)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"mount not permitted here: {r.stderr.decode().strip()}")
    return path


@pytest.fixture
def small_disk(tmp_path):
    d = _tmpfs(tmp_path / "full", "size=512k")
    yield d
    subprocess.run(["umount", str(d)], capture_output=True)


@pytest.fixture
def ro_disk(tmp_path):
    d = _tmpfs(tmp_path / "ro", "size=64k", "ro")
    yield d
    subprocess.run(["umount", str(d)], capture_output=True)


def test_a_full_disk_gives_one_line_and_no_hang(work, small_disk):
    """The reproduction of issue 15: solve --rrd on a nearly full file system hung and left its temporary
    (rerun's writer sometimes stalls there instead of failing: then the flush limit, shortened here, ends it)."""
    env = dict(os.environ, CI="true", RECONSTRUCT_RRD_FLUSH_TIMEOUT_S="5", RECONSTRUCT_WRITE_TIME_LIMIT_S="60")
    t0 = time.monotonic()
    r = subprocess.run([str(RECON), "solve", CASE, *FAST, "--report", small_disk / "r.md",
                        "--rrd", small_disk / "x.rrd"], cwd=work, capture_output=True, text=True, timeout=150,
                       env=env)
    assert time.monotonic() - t0 < 120
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write --rrd" in lines[0] and "No space left on device" in lines[0], r.stderr
    assert os.listdir(small_disk) == []
    # the text path: a CSV larger than the disk (8000 samples of this case: about 1.1 MB on a 512 kB disk; one that
    # fitted would exit 0 and fail the test)
    r = subprocess.run([str(RECON), "solve", CASE, "--samples", "8000", "--samples-out",
                        small_disk / "s.csv"], cwd=work, capture_output=True, text=True, timeout=180,
                       env=dict(os.environ, CI="true"))
    assert r.returncode == 2 and "No space left on device (ENOSPC)" in r.stderr, r.stderr
    assert os.listdir(small_disk) == []


def test_a_read_only_file_system_is_refused_before_any_work(work, ro_disk, no_work, capsys):
    assert run("solve", CASE, *FAST, "--report", ro_disk / "r.md") == 2
    assert "folder this user may write" in capsys.readouterr().err


def test_a_read_only_folder_is_refused_before_any_work(work, no_work, capsys):
    if os.geteuid() == 0:
        pytest.skip("running as root: folder permissions (chmod 0555) are not enforced; "
                    "see test_a_read_only_file_system_is_refused_before_any_work")
    d = work / "locked"
    d.mkdir()
    os.chmod(d, 0o555)
    try:
        assert run("simulate", SHOT, "--csv", d / "x.csv") == 2
        assert "folder this user may write" in capsys.readouterr().err
    finally:
        os.chmod(d, 0o755)


def test_the_recording_writer_reports_a_full_disk(small_disk, monkeypatch):
    """rerun only says its writer stopped; the one line says why (through the forked writer, as commands do)."""
    import numpy as np

    from reconstruct.output import recording
    monkeypatch.setattr(recording, "FLUSH_TIMEOUT_S", 5.0)

    def write(path):
        with recording.recording_into(path) as (rr, rec):
            for i in range(3000):
                rec.log(f"p/{i}", rr.Points3D(np.random.default_rng(i).random((100, 3))), static=True)
    t0 = time.monotonic()
    with pytest.raises(outputs.WriteFailed, match="No space left on device"):
        outputs.run_isolated(write, str(small_disk / "x.rrd"), time_limit=60)
    assert time.monotonic() - t0 < 60


def test_a_hung_writer_is_killed_at_its_time_limit(tmp_path):
    def hang(path):
        Path(path).write_bytes(b"x")
        time.sleep(60)
    t0 = time.monotonic()
    with pytest.raises(outputs.WriteFailed, match="did not finish within 1 s"):
        outputs.run_isolated(hang, str(tmp_path / "x"), time_limit=1.0)
    assert time.monotonic() - t0 < 10
    with pytest.raises(ChildProcessError):   # the child was reaped, none is left behind
        os.waitpid(-1, os.WNOHANG)


def test_a_bug_in_an_isolated_writer_is_reported_as_a_bug(tmp_path):
    def buggy(path):
        raise TypeError("a bug")
    with pytest.raises(RuntimeError, match="TypeError: a bug"):
        outputs.run_isolated(buggy, str(tmp_path / "x"), time_limit=30)


def test_a_read_only_target_file_is_not_replaced(work, no_work, capsys):
    if os.geteuid() == 0:
        pytest.skip("running as root: a file's write permission is not enforced")
    (work / "r.md").write_text("keep")
    os.chmod(work / "r.md", 0o444)
    assert run("solve", CASE, *FAST, "--report", "r.md") == 2
    assert "read-only" in capsys.readouterr().err
    assert (work / "r.md").read_text() == "keep"


def test_an_isolated_writer_reports_its_os_error(tmp_path):
    def enospc(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    with pytest.raises(outputs.WriteFailed, match=r"No space left on device \(ENOSPC\)"):
        outputs.run_isolated(enospc, str(tmp_path / "x"), time_limit=30)


# ---------------------------------------------------------------------------------------------------------------
# the single-file writers the TUI uses still work
# ---------------------------------------------------------------------------------------------------------------
def test_single_file_writers_still_work(tmp_path):
    from reconstruct.output.recording import atomic_recording, entity_paths
    from reconstruct.files import atomic_write_text
    atomic_write_text(tmp_path / "a.txt", "hello")
    assert (tmp_path / "a.txt").read_text() == "hello"
    os.chmod(tmp_path / "a.txt", 0o640)
    atomic_write_text(tmp_path / "a.txt", "again")          # an export over an existing file keeps its mode
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o640
    with atomic_recording(tmp_path / "a.rrd") as (rr, rec):
        rec.log("report", rr.TextDocument("x"), static=True)
    assert "/report" in entity_paths(tmp_path / "a.rrd")
    with pytest.raises(RuntimeError):
        with atomic_recording(tmp_path / "b.rrd") as (rr, rec):
            raise RuntimeError("a failing writer")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.rrd", "a.txt"]


# ---------------------------------------------------------------------------------------------------------------
# the loaders list every file they read (provenance), and every such file is protected
# ---------------------------------------------------------------------------------------------------------------
def test_the_loaders_list_bullet_profile_and_observation_files(work):
    from reconstruct.projectiles import bullets
    from reconstruct.inputs.observations import load_session
    from reconstruct.inputs.scene import load_case
    from reconstruct.inputs.shot import load_shot
    bullet_file = str(bullets.entry_path("litz-308-175-smk-g7"))
    ses = load_session(work / SESSION)
    assert str(work / OBS) in ses.inputs and bullet_file in ses.inputs
    assert bullet_file in load_case(work / CASE).inputs
    shutil.copy(CASES / "data" / "radiosonde_example.csv", work / "sonde.csv")
    text = (work / SHOT).read_text()
    start = text.index("[atmosphere]")
    end = text.index("\n[", start + 1)
    (work / "p.toml").write_text(text[:start] + '[atmosphere]\nmodel = "profile"\nprofile = "sonde.csv"\n' + text[end:])
    inputs = load_shot(work / "p.toml").inputs
    assert inputs[str(work / "sonde.csv")] == "atmosphere profile"


def test_an_atmosphere_profile_is_an_input_of_firing_table(work, no_work, capsys):
    shutil.copy(CASES / "data" / "radiosonde_example.csv", work / "sonde.csv")
    text = (work / SHOT).read_text()
    start = text.index("[atmosphere]")
    end = text.index("\n[", start + 1)
    (work / "p.toml").write_text(text[:start] + '[atmosphere]\nmodel = "profile"\nprofile = "sonde.csv"\n' + text[end:])
    h = sha(work / "sonde.csv")
    assert run("firing-table", "p.toml", "--csv", "sonde.csv") == 2
    assert "atmosphere profile" in capsys.readouterr().err
    assert sha(work / "sonde.csv") == h


def test_json_output_is_the_same_document_with_flat_parts_on_one_line():
    """report.dumps: json.dumps(indent=2)'s document (parsed, equal; NaN and inf as null), nested parts indented, a
    list or object holding no list or object on one line (a trajectory point per line)."""
    import json as _json
    import math as _math

    from reconstruct.output import report
    doc = {"a": 1, "b": [1, 2.5, None], "c": {"d": [{"x": 1.0, "y": _math.nan}, {"x": 2.0, "y": _math.inf}],
                                              "e": {}, "f": [], "g": "ü [x]"}, "h": [[1, 2], [3]]}
    text = report.dumps(doc)
    want = _json.loads(_json.dumps(report._clean(doc), indent=2))
    assert _json.loads(text) == want and want["c"]["d"][0]["y"] is None
    lines = text.splitlines()
    assert lines[0] == "{" and '  "b": [1, 2.5, null],' in lines
    assert '      {"x": 1.0, "y": null},' in lines and '    "e": {},' in lines and '    [1, 2],' in lines
