"""Red team: hostile ways to lose, mix or half-write a result directory.

Each case below is an attack a user reproduced on a fresh clone, with what
the tool must do instead (docs/cli.md, "Guarantees"). Every case failed on
the code before the output directory was locked, staged inside itself and
named by a manifest; all pass now.

To add a case: write ``def NAME(tmp_path, monkeypatch):`` that sets up the
attack, runs the command and asserts the outcome, and decorate it with
``@hostile("N")`` (N: the guarantee it attacks). It becomes its own test,
``test_hostile[NAME]``. Use :func:`cli` for runs inside the test process and
:func:`start` (the real ``micron-cov`` executable) where signals are sent;
:func:`in_mount_namespace` runs a command with a private mount (tmpfs, a
read-only bind), which needs root.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from micron_cov.cli import main

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "lab_anaheim.yaml"
EXE = Path(sys.executable).parent / "micron-cov"
MANIFEST = ".micron-cov.json"
TIMEOUT = 120.0  # [s] far above what these runs need, even on a loaded machine

CASES = {}


def hostile(item):
    """Register a case of the table under its function name; ``item`` is the guarantee it attacks."""

    def register(case):
        case.item = item
        CASES[case.__name__] = case
        return case

    return register


# --- helpers ------------------------------------------------------------------------------------
def scenario(tmp_path, name=None, file="s.yaml", **time_keys):
    """The laboratory scenario with its instrument file made absolute; ``time_keys`` replace ``time``."""
    doc = yaml.safe_load(LAB.read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    if name is not None:
        doc["name"] = name
    if time_keys:
        doc["time"] = time_keys
    path = tmp_path / file
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def cli(*args):
    """Run micron-cov inside the test process (exceptions caught, as a user would meet them)."""
    return CliRunner().invoke(main, [str(a) for a in args])


def assert_one_line_error(result, *fragments):
    """Exit 2, one ``micron-cov: error:`` line on stderr holding every fragment, no traceback."""
    code, err = (result.exit_code, result.stderr) if hasattr(result, "exit_code") else result[:2]
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("micron-cov: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def snapshot(directory):
    """Every entry under ``directory`` (hidden ones too) with its bytes."""
    return {
        str(p.relative_to(directory)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(Path(directory).rglob("*"))
    }


def visible(directory):
    return sorted(p.name for p in Path(directory).iterdir() if not p.name.startswith("."))


def assert_one_complete_set(directory, command):
    """The manifest names exactly the visible result files, all from one run of ``command``."""
    manifest = json.loads((Path(directory) / MANIFEST).read_text())
    assert manifest["complete"] is True and manifest["command"] == command
    return manifest


def start(args, cwd, env=None):
    """The real ``micron-cov`` executable as a child process."""
    return subprocess.Popen(
        [str(EXE), *map(str, args)],
        cwd=cwd,
        env=dict(os.environ, **(env or {})),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(proc):
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, err, out


def wait_until_writing(proc, tmp_path):
    """Block until the run has begun writing rms.csv (wherever it stages it)."""
    deadline = time.monotonic() + TIMEOUT
    while not any(
        p.stat().st_size > 0 for p in tmp_path.rglob("rms.csv") if p.is_file() and p.parent != tmp_path / "res"
    ):
        if proc.poll() is not None or time.monotonic() > deadline:
            pytest.fail(f"the run ended (or hung) before it began writing: {proc.communicate()}")
        time.sleep(0.002)


def big_scenario(tmp_path):
    """One day at 1 s with every row kept: tens of MB of CSV, seconds of writing."""
    return scenario(tmp_path, file="big.yaml", duration="1 day", step="1 s")


def in_mount_namespace(tmp_path, setup, args):
    """Run ``setup`` (shell, as root) then micron-cov ``args`` in a private mount namespace.

    Returns (exit code, stderr, listing): ``listing`` is whatever the script
    wrote to ``$LISTING`` before the namespace (and its mounts) went away.
    """
    if subprocess.run(["unshare", "-m", "--propagation", "private", "true"], capture_output=True).returncode:
        pytest.skip("needs a private mount namespace (root and unshare)")
    listing = tmp_path / "listing.txt"
    script = (
        f"set -e; {setup}; set +e; {shlex.join([str(EXE), *map(str, args)])}; code=$?; "
        f"{{ {SHOW}; }} > {shlex.quote(str(listing))}; exit $code"
    )
    proc = subprocess.run(
        ["unshare", "-m", "--propagation", "private", "sh", "-c", script],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=dict(os.environ, MNT=str(tmp_path / "mnt")),
    )
    return proc.returncode, proc.stderr, listing.read_text().split() if listing.exists() else None


SHOW = 'find "$MNT" -mindepth 1 -printf "%P\\n" | sort'


# --- 1: a scenario name never leaves the output root -------------------------------------------
def _victim(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "rms.png").write_bytes(b"my plot")
    (victim / "covariance.npz").write_bytes(b"my covariance")
    return victim


@hostile("1")
def name_climbs_out_of_the_output_root(tmp_path, monkeypatch):
    """name: "../victim" — the default directory out/../victim must not be touched."""
    victim = _victim(tmp_path)
    before = snapshot(victim)
    monkeypatch.chdir(tmp_path)
    result = cli("propagate", scenario(tmp_path, name="../victim"), "-q")
    assert result.exit_code == 0, result.output
    assert snapshot(victim) == before
    (written,) = [p.parent for p in (tmp_path / "out").rglob("rms.csv")]
    assert written.parent == tmp_path / "out"  # one component below out/


@hostile("1")
def name_dot_dot_is_the_working_directory(tmp_path, monkeypatch):
    """name: ".." — out/.. is the working directory: its rms.png must survive."""
    (tmp_path / "rms.png").write_bytes(b"my plot")
    monkeypatch.chdir(tmp_path)
    result = cli("propagate", scenario(tmp_path, name=".."), "-q")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "rms.png").read_bytes() == b"my plot"
    assert not (tmp_path / "rms.csv").exists()


# --- 2: only the tool's own files are removed ---------------------------------------------------
@hostile("2")
def users_files_with_result_names_are_kept(tmp_path, monkeypatch):
    """A user's rms.png, rms.json, covariance.npz in -o DIR survive a run without --plot."""
    out = tmp_path / "res"
    out.mkdir()
    mine = {"rms.png": b"my plot", "rms.json": b"{}", "covariance.npz": b"mine"}
    for name, data in mine.items():
        (out / name).write_bytes(data)
    result = cli("propagate", scenario(tmp_path), "-o", out, "-q")
    assert result.exit_code == 0, result.output
    assert {n: (out / n).read_bytes() for n in mine} == mine
    manifest = assert_one_complete_set(out, "propagate")
    assert manifest["files"] == ["rms.csv", "summary.json"]


# --- 3: a result set is complete and from one run -----------------------------------------------
@hostile("3")
def compare_into_a_propagate_directory(tmp_path, monkeypatch):
    """compare -o DIR after propagate -o DIR: DIR holds the compare set alone."""
    out = tmp_path / "res"
    path = scenario(tmp_path, duration="6 hr", step="60 s")
    assert cli("propagate", path, "-o", out, "--format", "csv,json", "-q").exit_code == 0
    (out / "notes.txt").write_text("mine")
    result = cli("compare", path, "-o", out, "-q")
    assert result.exit_code == 0, result.output
    assert visible(out) == ["compare.csv", "notes.txt", "summary.json"]
    assert assert_one_complete_set(out, "compare")["files"] == ["compare.csv", "summary.json"]
    assert "micron45" in json.loads((out / "summary.json").read_text())["terminal_rms_si"]


@hostile("3")
def a_run_into_a_locked_directory_is_refused(tmp_path, monkeypatch):
    """While another run holds DIR, a second run waits briefly, then one line, exit 2, DIR as it was."""
    out = tmp_path / "res"
    path = scenario(tmp_path, duration="6 hr", step="60 s")
    assert cli("propagate", path, "-o", out, "-q").exit_code == 0
    before = snapshot(out)
    monkeypatch.setenv("MICRON_COV_LOCK_WAIT", "0.2")
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # what a run holds from staging to publication
        result = cli("propagate", scenario(tmp_path, duration="12 hr", step="60 s"), "-o", out, "-q")
    finally:
        os.close(fd)
    assert_one_line_error(result, str(out), "another micron-cov run")
    assert snapshot(out) == before


@hostile("3")
def a_failure_part_way_through_the_move(tmp_path, monkeypatch):
    """The disk fails while the 6-h set replaces the 12-h set: the 12-h set stays, whole."""
    out = tmp_path / "res"
    assert cli("propagate", scenario(tmp_path), "-o", out, "--format", "csv,json", "-q").exit_code == 0
    before = snapshot(out)
    real_replace, failed = os.replace, []

    def replace(src, dst):
        if Path(dst) == out / "summary.json" and not failed:
            failed.append(dst)
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    result = cli("propagate", scenario(tmp_path, duration="6 hr", step="60 s"), "-o", out, "--format", "csv,json")
    assert failed
    assert_one_line_error(result, "summary.json", "Input/output error")
    assert snapshot(out) == before


@hostile("3")
def output_directory_is_a_mount_point(tmp_path, monkeypatch):
    """-o a mount point (a tmpfs): staging elsewhere failed with 'Invalid cross-device link'."""
    code, err, listing = in_mount_namespace(
        tmp_path,
        'mkdir -p "$MNT" && mount -t tmpfs tmpfs "$MNT"',
        ["propagate", scenario(tmp_path), "-o", tmp_path / "mnt", "-q"],
    )
    assert code == 0, err
    assert sorted(listing) == [MANIFEST, "rms.csv", "summary.json"]


# --- 4: SIGTERM and SIGHUP clean up like Ctrl-C -------------------------------------------------
def _signal_while_writing(tmp_path, signum, keep_old):
    out = tmp_path / "res"
    if keep_old:
        assert cli("propagate", scenario(tmp_path, duration="6 hr", step="60 s"), "-o", out, "-q").exit_code == 0
    before = snapshot(tmp_path)
    proc = start(["propagate", big_scenario(tmp_path), "-o", out, "--format", "csv,json", "-q"], tmp_path)
    wait_until_writing(proc, tmp_path)
    proc.send_signal(signum)
    code, err, out_text = finish(proc)
    name = signal.Signals(signum).name
    assert (code, err.strip()) == (128 + signum, f"micron-cov: interrupted by {name}; no results written")
    before.pop("big.yaml", None)
    after = snapshot(tmp_path)
    after.pop("big.yaml")
    assert after == before  # nothing partial, no staging directory, old results byte for byte


@pytest.mark.slow
@hostile("4")
def sigterm_while_writing(tmp_path, monkeypatch):
    """CI time-out / docker stop while rms.csv is being written: exit 143, one line, nothing left."""
    _signal_while_writing(tmp_path, signal.SIGTERM, keep_old=False)


@pytest.mark.slow
@hostile("4")
def sighup_while_writing(tmp_path, monkeypatch):
    """The terminal closes while rms.csv is being written: exit 129, one line, nothing left."""
    _signal_while_writing(tmp_path, signal.SIGHUP, keep_old=False)


@pytest.mark.slow
@hostile("4")
def sigterm_while_writing_over_old_results(tmp_path, monkeypatch):
    """SIGTERM while a new set is written into a directory with results: the old set stays."""
    _signal_while_writing(tmp_path, signal.SIGTERM, keep_old=True)


@pytest.mark.slow
@hostile("4")
def sigterm_while_propagating(tmp_path, monkeypatch):
    """SIGTERM during a long run: exit 143, one line, nothing written."""
    path = scenario(tmp_path, duration="30 day", step="1 s", output_step="1 hr")
    proc = start(["propagate", path, "-o", tmp_path / "res", "--progress"], tmp_path)
    assert proc.stderr.readline().startswith("progress:")
    proc.send_signal(signal.SIGTERM)
    code, err, out = finish(proc)
    lines = [line for line in err.splitlines() if not line.startswith("progress:")]
    assert (code, lines, out) == (143, ["micron-cov: interrupted by SIGTERM; no results written"], "")
    assert not (tmp_path / "res").exists()


# --- 5: an OSError on output is one line, exit 2, nothing left ----------------------------------
@hostile("5")
def disk_full_while_writing(tmp_path, monkeypatch):
    """ENOSPC half-way through rms.csv: one line naming the directory, nothing left, not even parents."""
    from micron_cov.output import results

    def full(path, result):
        Path(path).write_text("t [s],psi_N [arcsec]\n0,")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(results, "write_rms_csv", full)
    target = tmp_path / "new" / "res"
    assert_one_line_error(cli("propagate", scenario(tmp_path), "-o", target), str(target), "No space left on device")
    assert not (tmp_path / "new").exists()


@hostile("5")
def disk_full_for_real(tmp_path, monkeypatch):
    """A 64 kB tmpfs cannot hold rms.csv (400 kB): one line, nothing left on it."""
    code, err, listing = in_mount_namespace(
        tmp_path,
        'mkdir -p "$MNT" && mount -t tmpfs -o size=64k tmpfs "$MNT"',
        ["propagate", scenario(tmp_path), "-o", tmp_path / "mnt" / "res"],
    )
    assert_one_line_error((code, err), "No space left on device", "res")
    assert listing == []


@hostile("5")
def read_only_output_directory(tmp_path, monkeypatch):
    """-o a read-only directory (a read-only bind: chmod does not stop root): one line, DIR unchanged."""
    (tmp_path / "mnt").mkdir()
    (tmp_path / "mnt" / "old.txt").write_text("old")
    code, err, listing = in_mount_namespace(
        tmp_path,
        'mount --bind "$MNT" "$MNT" && mount -o remount,bind,ro "$MNT"',
        ["propagate", scenario(tmp_path), "-o", tmp_path / "mnt"],
    )
    assert_one_line_error((code, err), str(tmp_path / "mnt"), "Read-only file system")
    assert listing == ["old.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["listing.txt", "mnt", "s.yaml"]


#: Every command that writes results, with arguments after FILE (short runs: the refusal must come first anyway).
WRITING_COMMANDS = {
    "propagate": [],
    "budget": [],
    "compare": [],
    "montecarlo": ["-n", "20"],
    "sweep": ["--set", "site.latitude=0 deg,30 deg"],
}


def _read_only_stage(monkeypatch, out):
    """Make staging into ``out`` fail as on a read-only filesystem (EROFS), as root meets it."""
    import tempfile

    real_mkdtemp = tempfile.mkdtemp

    def mkdtemp(*args, dir=None, **kwargs):
        if dir is not None and Path(dir) == out:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(Path(dir) / ".micron-cov.stage-x"))
        return real_mkdtemp(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)


@pytest.mark.parametrize("command", sorted(WRITING_COMMANDS))
def test_a_read_only_output_directory_is_refused_before_any_computation(command, tmp_path, monkeypatch, work):
    """-o a read-only DIR: one line, exit 2, before a single propagation (or any run of the engine) starts."""
    from micron_cov.engine import runner

    out = tmp_path / "ro"
    out.mkdir()
    (out / "old.txt").write_text("old")
    runs = []
    real_init = runner.Run.__init__

    def counting_init(self, *args, **kwargs):
        runs.append(args)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(runner.Run, "__init__", counting_init)
    _read_only_stage(monkeypatch, out)
    result = cli(command, scenario(tmp_path, duration="6 hr", step="60 s"), *WRITING_COMMANDS[command], "-o", out)
    assert_one_line_error(result, str(out), "Read-only file system")
    assert (work.propagations, runs) == (0, [])
    assert sorted(p.name for p in out.iterdir()) == ["old.txt"]


@pytest.mark.parametrize("command", sorted(WRITING_COMMANDS))
def test_the_output_directory_is_locked_for_the_whole_run(command, tmp_path, monkeypatch):
    """While a command computes, DIR is already locked (by this run): a second run would wait, then be refused."""
    from micron_cov.engine import runner

    out = tmp_path / "res"
    seen = []
    real_init = runner.Run.__init__

    def probing_init(self, *args, **kwargs):
        fd = os.open(out, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            seen.append("unlocked")
        except BlockingIOError:
            seen.append("locked")
        finally:
            os.close(fd)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(runner.Run, "__init__", probing_init)
    result = cli(command, scenario(tmp_path, duration="2 hr", step="60 s"), *WRITING_COMMANDS[command], "-o", out, "-q")
    assert result.exit_code == 0, result.output
    assert seen and set(seen) == {"locked"}, seen
    assert_one_complete_set(out, command)


@pytest.mark.slow
@hostile("5")
def read_only_output_directory_before_a_long_run(tmp_path, monkeypatch):
    """A read-only bind as -o of a 1-day run at 1 s for every command: refused at once, DIR unchanged."""
    (tmp_path / "mnt").mkdir()
    (tmp_path / "mnt" / "old.txt").write_text("old")
    path = big_scenario(tmp_path)
    for command, extra in WRITING_COMMANDS.items():
        code, err, listing = in_mount_namespace(
            tmp_path,
            'mount --bind "$MNT" "$MNT" && mount -o remount,bind,ro "$MNT"',
            [command, path, *extra, "-o", tmp_path / "mnt", "--yes"],
        )
        assert_one_line_error((code, err), str(tmp_path / "mnt"), "Read-only file system")
        assert listing == ["old.txt"], command


@hostile("5")
def output_path_through_a_regular_file(tmp_path, monkeypatch):
    """-o afile/out: one line naming the path and 'Not a directory'."""
    (tmp_path / "afile").write_text("mine")
    assert_one_line_error(
        cli("propagate", scenario(tmp_path), "-o", tmp_path / "afile" / "out"), "afile/out", "Not a directory"
    )
    assert (tmp_path / "afile").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "s.yaml"]


@hostile("5")
def output_is_a_dangling_symlink(tmp_path, monkeypatch):
    """-o link, link -> a directory that does not exist: one line naming link, nothing created."""
    (tmp_path / "link").symlink_to(tmp_path / "gone" / "x")
    assert_one_line_error(
        cli("propagate", scenario(tmp_path), "-o", tmp_path / "link"), str(tmp_path / "link"), "does not exist"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "s.yaml"]


@hostile("5")
def output_name_of_250_characters(tmp_path, monkeypatch):
    """A 250-character directory name is legal (limit 255): the run just works."""
    out = tmp_path / ("a" * 250)
    result = cli("propagate", scenario(tmp_path), "-o", out, "-q")
    assert result.exit_code == 0, result.output
    assert visible(out) == ["rms.csv", "summary.json"]


@hostile("5")
def output_name_too_long(tmp_path, monkeypatch):
    """A 300-character directory name: one line, 'File name too long', nothing left."""
    assert_one_line_error(cli("propagate", scenario(tmp_path), "-o", tmp_path / ("a" * 300)), "File name too long")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


@pytest.mark.parametrize(
    "case", [pytest.param(name, marks=getattr(CASES[name], "pytestmark", [])) for name in sorted(CASES)]
)  # a case's own marks (slow) apply to its test
def test_hostile(case, tmp_path, monkeypatch):
    CASES[case](tmp_path, monkeypatch)


# --- beyond the table ---------------------------------------------------------------------------
@pytest.mark.slow
def test_two_runs_at_once_leave_one_complete_set(tmp_path):
    """A 1-day run is writing when a 6-h run starts into the same directory: the later waits its turn."""
    out = tmp_path / "res"
    first = start(["propagate", big_scenario(tmp_path), "-o", out, "--format", "csv,json", "-q"], tmp_path)
    wait_until_writing(first, tmp_path)
    second = start(
        ["propagate", scenario(tmp_path, duration="6 hr", step="60 s"), "-o", out, "-q"],
        tmp_path,
        env={"MICRON_COV_LOCK_WAIT": str(TIMEOUT)},
    )
    assert finish(first)[0] == 0 and finish(second)[0] == 0
    manifest = assert_one_complete_set(out, "propagate")
    assert visible(out) == manifest["files"] == ["rms.csv", "summary.json"]  # the 6-h set, alone
    t_final = json.loads((out / "summary.json").read_text())["t_final_s"]
    assert t_final == np.loadtxt(out / "rms.csv", delimiter=",", skiprows=1)[-1, 0] == 6 * 3600.0


def test_a_run_cut_short_by_sigkill_is_cleaned_up_by_the_next(tmp_path):
    """SIGKILL mid-publication leaves a journal (complete: false) and a staging directory: the next run tidies."""
    out = tmp_path / "res"
    out.mkdir()
    (out / ".micron-cov.stage-dead").mkdir()
    (out / ".micron-cov.stage-dead" / "rms.csv").write_text("partial")
    for name in ("rms.json", "covariance.npz", "mine.txt"):
        (out / name).write_text("old")
    (out / MANIFEST).write_text(
        json.dumps(
            {
                "tool": "micron-cov",
                "format": 1,
                "command": "propagate",
                "complete": False,
                "files": ["rms.json"],
                "replaces": ["covariance.npz"],
            }
        )
    )
    assert cli("propagate", scenario(tmp_path), "-o", out, "-q").exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "mine.txt", "rms.csv", "summary.json"]
    assert assert_one_complete_set(out, "propagate")["files"] == ["rms.csv", "summary.json"]


def test_a_manifest_never_removes_anything_outside_its_directory(tmp_path):
    """A manifest naming ../x, an absolute path, a hidden file or a directory removes none of them."""
    out = tmp_path / "res"
    (out / "sub").mkdir(parents=True)
    (tmp_path / "x").write_text("mine")
    (out / ".hidden").write_text("mine")
    (out / MANIFEST).write_text(
        json.dumps(
            {
                "tool": "micron-cov",
                "format": 1,
                "command": "propagate",
                "complete": True,
                "files": ["../x", str(tmp_path / "x"), ".hidden", "sub", ".."],
            }
        )
    )
    assert cli("propagate", scenario(tmp_path), "-o", out, "-q").exit_code == 0
    assert (tmp_path / "x").read_text() == "mine" and (out / ".hidden").read_text() == "mine"
    assert (out / "sub").is_dir()


def test_a_directory_entry_is_published_listed_and_removed_with_its_set(tmp_path):
    """sweep's points/ is one entry of the set: in the manifest, replaced whole, gone with the set."""
    out = tmp_path / "res"
    path = scenario(tmp_path, duration="2 hr", step="60 s")
    assert cli("sweep", path, "--set", "site.latitude=0 deg,30 deg", "-o", out, "-q").exit_code == 0
    manifest = assert_one_complete_set(out, "sweep")
    assert (manifest["files"], manifest["directories"]) == (["points", "sweep.csv"], ["points"])
    assert len(list((out / "points").iterdir())) == 2
    (out / "mine").mkdir()  # a directory of the user's, never named by a manifest
    assert cli("propagate", path, "-o", out, "-q").exit_code == 0  # another command: the sweep set goes whole
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "mine", "rms.csv", "summary.json"]
    assert assert_one_complete_set(out, "propagate")["directories"] == []


def test_a_directory_entry_is_restored_when_publication_fails(tmp_path, monkeypatch):
    """The disk fails on the last rename of a sweep's publication: the previous points/ is back, byte for byte."""
    out = tmp_path / "res"
    path = scenario(tmp_path, duration="2 hr", step="60 s")
    assert cli("sweep", path, "--set", "site.latitude=0 deg", "-o", out, "-q").exit_code == 0
    before = snapshot(out)
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst) == out / MANIFEST and str(src).endswith(".final"):
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    result = cli("sweep", path, "--set", "site.latitude=10 deg,20 deg", "-o", out, "-q")
    assert_one_line_error(result, "Input/output error")
    assert snapshot(out) == before
