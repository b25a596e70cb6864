"""What every command shows its user: one argument parser style, logging with -v/-q, one progress display.

    ap = console.parser(prog="auvsim generate", description="...")   # -v/--verbose, -q/--quiet, defaults in --help
    args = ap.parse_args(argv)                                          # configures logging
    with console.progress(total=64, desc="trajectories") as bar:
        bar.update()

Messages go to stderr through `logging` (logger "auvsim"): warnings and
errors always, information by default, debug with -vv; -q keeps warnings and
errors only and hides the progress display. Results (JSON, tables) are the
commands' stdout and are never hidden. The progress display is a tqdm bar on
a terminal and a plain line every LOG_EVERY_S seconds (and at the end) when
stderr is a file or a pipe, so that logs stay readable.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import logging
import os
import signal
import sys
import threading
import time

LOG = logging.getLogger("auvsim")
#: seconds between progress lines when stderr is not a terminal
LOG_EVERY_S = 30.0
_state = {"quiet": False}


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default once, and only when there is one to show (not None, an empty list
    or a flag's False; not when the help text already says it)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            "default" in text
            or not action.option_strings
            or action.default is argparse.SUPPRESS
            or action.default is None
            or action.default is False
            or action.default == []
        ):
            return text
        return text + " (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """ArgumentParser with defaults shown in --help and -v/-q on every command and subcommand."""

    def __init__(self, *args, **kw):
        kw.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kw)
        # SUPPRESS: a subcommand's defaults must not overwrite -v/-q given before it
        self.add_argument(
            "-v", "--verbose", action="count", default=argparse.SUPPRESS, help="more messages (-vv: debug)"
        )
        self.add_argument(
            "-q",
            "--quiet",
            action="store_true",
            default=argparse.SUPPRESS,
            help="warnings and errors only, no progress display",
        )

    def parse_args(self, args=None, namespace=None):
        ns = super().parse_args(args, namespace)
        ns.verbose, ns.quiet = getattr(ns, "verbose", 0), getattr(ns, "quiet", False)
        configure(ns.verbose, ns.quiet)
        handle_sigterm()
        return ns


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C (a KeyboardInterrupt), so that a command cleans up
    as it does for Ctrl-C: whole trajectories kept, a message, exit code 143 (128 + 15)."""


def _raise_terminated(signum, frame):
    raise Terminated()


def handle_sigterm() -> None:
    """From now on SIGTERM raises Terminated in the main thread (every command's parse_args calls this),
    and a stop that Python could not raise is sent again (see _stop_sent_again)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)
        if sys.unraisablehook is not _stop_sent_again:
            _stop_sent_again.previous = sys.unraisablehook
            sys.unraisablehook = _stop_sent_again


#: seconds after which a stop that a finalizer swallowed is sent again
RESEND_AFTER_S = 0.05


def _stop_sent_again(unraisable) -> None:
    """sys.unraisablehook: Python runs a signal's handler at any point of the main thread, a finalizer
    or a weakref callback included, where the KeyboardInterrupt or Terminated it raises cannot
    propagate and would be lost behind an "Exception ignored" traceback. Such a stop is sent to the
    main thread again by a timer thread, RESEND_AFTER_S later, so that its handler runs once the
    finalizer has returned (a signal raised from here, or sent at once, runs its handler inside this
    hook). Anything else goes to the hook that was in place before."""
    exc = unraisable.exc_value
    if isinstance(exc, KeyboardInterrupt):
        signum = signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT
        timer = threading.Timer(RESEND_AFTER_S, signal.pthread_kill, (threading.main_thread().ident, signum))
        timer.daemon = True
        timer.start()
        return
    _stop_sent_again.previous(unraisable)


#: the signals that stop a command (Ctrl-C, SIGTERM)
STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


#: while a stop_signals_held block is open: (the handlers it replaced, the signals it caught as
#: [(pid, signum)], its recording handler); None otherwise
_held = None


@contextlib.contextmanager
def stop_signals_held():
    """Ctrl-C and SIGTERM held inside the block and raised right after it: for a fork, whose at-fork
    hooks (logging's lock release) would swallow the exception with an "Exception ignored" traceback.
    Two holds, because the kernel hands a signal sent to the process to any thread that does not
    block it: this thread's signal mask (which a forked child inherits), and, in the main thread,
    handlers that only record a signal whichever thread took it; on leaving, the handlers and the
    mask are restored and a recorded signal is raised again. A forked child starts with them held:
    it calls release_stop_signals()."""
    global _held
    pending = []

    def record(signum, frame):
        pending.append((os.getpid(), signum))

    main = threading.current_thread() is threading.main_thread()
    saved = {s: signal.signal(s, record) for s in STOP_SIGNALS} if main else {}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    _held = (saved, pending, record)
    try:
        yield
    finally:
        _held = None
        for s, h in saved.items():
            signal.signal(s, h)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # one pending here reaches its restored handler now
        _raise_recorded(pending)


def _raise_recorded(pending) -> None:
    """Raise again, to the handlers now in place, the stop signals recorded in this process."""
    for pid, s in pending:
        if pid == os.getpid():
            signal.raise_signal(s)


def release_stop_signals() -> None:
    """In a child forked inside stop_signals_held: its handlers back (those it has not set since) and
    Ctrl-C and SIGTERM delivered again."""
    held = _held
    if held is not None:
        saved, _, record = held
        for s, h in saved.items():
            if signal.getsignal(s) is record:
                signal.signal(s, h)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    if held is not None:
        _raise_recorded(held[1])


def stopped(exc: KeyboardInterrupt) -> tuple[str, int]:
    """(what happened, exit code) for Ctrl-C (130) or SIGTERM (143)."""
    return ("terminated (SIGTERM)", 143) if isinstance(exc, Terminated) else ("interrupted", 130)


def error(prog: str, message) -> int:
    """Report a command's bad input or failure as `PROG: error: MESSAGE` on stderr (no traceback)
    and give its exit code, 2: `return console.error("auvsim generate", exc)`."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    return 2


def parser(**kw) -> argparse.ArgumentParser:
    """An argument parser for an auvsim command (see the module doc)."""
    return _Parser(**kw)


class _Stderr(logging.StreamHandler):
    """A handler writing to whatever sys.stderr is when a message is emitted (tests and tools swap it)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def configure(verbose: int = 0, quiet: bool = False) -> None:
    """Logging of the "auvsim" logger to stderr at the level -v/-q ask for."""
    level = logging.WARNING if quiet else (logging.DEBUG if verbose >= 2 else logging.INFO)
    _state["quiet"] = bool(quiet)
    LOG.setLevel(level)
    if not any(isinstance(h, _Stderr) for h in LOG.handlers):
        h = _Stderr()
        h.setFormatter(logging.Formatter("%(name)s: %(message)s"))
        LOG.addHandler(h)
        LOG.propagate = False


def logger(name: str) -> logging.Logger:
    """The logger of one module or command, under "auvsim"."""
    return LOG.getChild(name)


class _LogLines:
    """Progress as plain lines for logs: one every LOG_EVERY_S seconds and one at the end."""

    def __init__(self, total, desc, unit, initial=0, log=None):
        self.total, self.desc, self.unit, self.n = total, desc, unit, initial
        self.postfix = ""
        self.t0 = self._last = time.perf_counter()
        self.log = log or LOG

    def update(self, k: int = 1):
        self.n += k
        now = time.perf_counter()
        if now - self._last >= LOG_EVERY_S or (self.total is not None and self.n >= self.total):
            self._last = now
            of = f"/{self.total}" if self.total is not None else ""
            extra = f", {self.postfix}" if self.postfix else ""
            self.log.info(f"{self.desc}: {self.n}{of} {self.unit}, {now - self.t0:.0f} s{extra}")

    def set_postfix_str(self, text: str, refresh: bool = True):
        self.postfix = text

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Silent(_LogLines):
    def update(self, k: int = 1):
        self.n += k


def progress(total=None, desc: str = "", unit: str = "it", initial: int = 0, enabled: bool = True):
    """A progress display with update(k), set_postfix_str(text) and close() (also a context manager):
    a tqdm bar on a terminal, periodic log lines otherwise, nothing when -q or enabled=False."""
    if not enabled or _state["quiet"]:
        return _Silent(total, desc, unit, initial)
    if sys.stderr.isatty():
        return _bar_class()(total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr, dynamic_ncols=True)
    return _LogLines(total, desc, unit, initial)


@functools.cache
def _bar_class():
    """tqdm without its monitor thread (which only retunes the refresh of stalled bars): a progress
    bar starts no thread, so local workers can still be forked (data.workers.process_context)."""
    from tqdm import tqdm

    class Bar(tqdm):
        monitor_interval = 0

    return Bar
