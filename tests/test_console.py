"""One console for every command: -v/-q and defaults in --help everywhere, progress as log lines in a log."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from auvsim.cli import COMMANDS, IMPORTERS, main

ROOT = Path(__file__).resolve().parent.parent
HELPS = (
    [[c] for c in COMMANDS if c not in ("train", "experiments")]
    + [["import", i] for i in IMPORTERS]
    + [["train", "pretrain"], ["train", "finetune"], ["experiments", "run"], ["experiments", "report"]]
)


@pytest.mark.parametrize("cmd", HELPS, ids=" ".join)
def test_every_command_has_verbosity_and_shows_defaults(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*cmd, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "-v, --verbose" in text and "-q, --quiet" in text, text
    flat = " ".join(text.split())
    # a default is shown once, and only where there is one (never None, an empty list or a flag's False)
    for empty in ("(default: None)", "(default: [])", "(default: False)"):
        assert empty not in flat, (empty, text)
    assert not re.search(r"\(default[ :][^)]*\) \(default:", flat), text


def test_help_shows_the_defaults_there_are():
    """generate's --help names its real defaults and lists every shipped preset and example mission."""
    import contextlib
    import io

    from auvsim.data.config import preset_names
    from auvsim.guidance.missions import examples

    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main(["generate", "--help"])
    flat = " ".join(out.getvalue().split())
    assert "local worker processes (default: 1)" in flat and "(default: quick)" in flat
    assert all(p in flat for p in preset_names()) and all(m in flat for m in examples())


def _generate(tmp_path, *extra):
    return subprocess.run(
        [
            sys.executable,
            str(ROOT / "generate.py"),
            "--preset",
            "quick",
            "--trajectories",
            "2",
            "--duration",
            "5",
            "--out",
            str(tmp_path / "x.h5"),
            "--overwrite",
            *extra,
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def test_progress_in_a_log_is_plain_lines_and_quiet_hides_it(tmp_path):
    r = _generate(tmp_path)
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr  # no carriage returns piling up in a log
    assert "auvsim.generate: 2 trajectories x 5 s" in r.stderr
    assert "auvsim: generate: 2/2 trajectories" in r.stderr  # the last progress line
    q = _generate(tmp_path, "-q")
    assert q.returncode == 0 and q.stderr == "", q.stderr
    assert q.stdout.startswith("{")  # the result is never hidden


def test_verbosity_before_or_after_a_subcommand(tmp_path):
    """argparse subparsers would reset -q given before the subcommand; the shared parser keeps it."""
    from auvsim import console

    ap = console.parser(prog="x")
    sub = ap.add_subparsers(dest="cmd")
    sub.add_parser("run")
    assert ap.parse_args(["-q", "run"]).quiet is True
    assert ap.parse_args(["run", "-q"]).quiet is True
    assert ap.parse_args(["run"]).quiet is False and ap.parse_args(["-vv", "run"]).verbose == 2


def test_version_and_one_program_name_in_every_usage_line(capsys):
    """`auvsim --version` prints the version; each command's usage line starts with `auvsim`."""
    from auvsim import __version__
    from auvsim.cli import COMMANDS, IMPORTERS
    from auvsim.cli import main as auvsim_main

    assert auvsim_main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"auvsim {__version__}"
    for cmd in [*COMMANDS, *(f"import {k}" for k in IMPORTERS)]:
        with pytest.raises(SystemExit):
            auvsim_main([*cmd.split(), "--help"])
        usage = capsys.readouterr().out.splitlines()[0]
        assert usage.startswith("usage: auvsim "), (cmd, usage)


@pytest.mark.parametrize("other_thread", [False, True])
def test_a_stop_signal_inside_stop_signals_held_is_raised_right_after_the_block(other_thread):
    """SIGTERM sent inside the block (as during a fork) is not raised there, but on leaving it, as the
    command's Terminated; nothing is lost. With another thread alive (torch's, numba's, a pool's) the
    kernel hands a process-directed signal to a thread that does not block it, so a signal mask of
    the calling thread alone is not enough (the full suite once raised it inside the block)."""
    import os
    import signal
    import threading
    import time

    from auvsim import console

    done = threading.Event()
    helper = threading.Thread(target=done.wait, daemon=True)
    if other_thread:
        helper.start()
    old = signal.signal(signal.SIGTERM, console._raise_terminated)
    reached_end_of_block = False
    try:
        with pytest.raises(console.Terminated):
            with console.stop_signals_held():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # time for whichever thread the kernel chose to take it
                for _ in range(1000):  # bytecode boundaries at which a handler would run
                    pass
                reached_end_of_block = True
    finally:
        signal.signal(signal.SIGTERM, old)
        done.set()
    assert reached_end_of_block
    assert signal.getsignal(signal.SIGTERM) is old and signal.SIGTERM not in signal.pthread_sigmask(
        signal.SIG_BLOCK, []
    )


_FINALIZER_STOP = """
import signal, sys, time, weakref
from auvsim import console
console.handle_sigterm()
signal.signal(signal.SIGINT, signal.default_int_handler)

class Held:
    pass

def stop_here(*_):
    signal.raise_signal(signal.{sig})  # its handler runs here, where its exception cannot propagate

try:
    if "{where}" == "finalizer":
        type("Stops", (), {{"__del__": stop_here}})()
    else:
        held = Held()
        ref = weakref.ref(held, stop_here)
        del held
    for _ in range(100):
        time.sleep(0.05)
    print("went on")
except KeyboardInterrupt as exc:
    print(type(exc).__name__)
    sys.exit(console.stopped(exc)[1])
"""


@pytest.mark.parametrize("where", ["finalizer", "weakref callback"])
@pytest.mark.parametrize("sig, code, name", [("SIGTERM", 143, "Terminated"), ("SIGINT", 130, "KeyboardInterrupt")])
def test_a_stop_that_a_finalizer_swallowed_is_raised_after_it(where, sig, code, name):
    """Python runs a signal's handler at any bytecode boundary, a finalizer or a weakref callback
    included (one inside WeakValueDictionary once made the SIGTERM test of generate flake); there
    the exception is only printed as "Exception ignored". The stop must still stop the command, with
    its exit code and no traceback."""
    p = subprocess.run(
        [sys.executable, "-c", _FINALIZER_STOP.format(sig=sig, where=where)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == code and p.stdout.strip() == name, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr and "Exception ignored" not in p.stderr, p.stderr
