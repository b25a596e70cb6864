"""auvsim.jitcache: a cached compiled function recompiles after an edit of a file it inlines."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from auvsim import jitcache

CALLEE = """
import numba

@numba.njit(cache=True)
def f(x):
    return x + {step}
"""
MIDDLE = """
import numba
from auvsim.jitcache import depends_on
from pkgx.callee import f

@numba.njit(cache=True)
def h(x):
    return f(x) + 10

depends_on(h, f)
"""
GUARDED = """
import numba
from auvsim.jitcache import depends_on
from pkgx.middle import h

@numba.njit(cache=True)
def g(x):
    return h(x) * 2

FLUSHED = depends_on(g, h)
"""
PLAIN = """
import numba
from pkgx.callee import f

@numba.njit(cache=True)
def g(x):
    return f(x) * 2
"""
RUN = "import pkgx.guarded as a, pkgx.plain as b; print(a.g(1), b.g(1), a.FLUSHED)"


def _run(root: Path) -> list[str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", RUN], cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_an_edit_of_an_inlined_file_recompiles_its_cached_callers(tmp_path):
    """g inlines h (another file), which inlines f (a third): after an edit of f's file only, the
    guarded g runs the new f (transitively, through h's declaration); an unguarded cached caller
    keeps running the old one, which is numba's behaviour that makes the guard necessary."""
    pkg = tmp_path / "pkgx"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name, text in (("middle", MIDDLE), ("guarded", GUARDED), ("plain", PLAIN)):
        (pkg / f"{name}.py").write_text(textwrap.dedent(text))
    callee = pkg / "callee.py"
    callee.write_text(CALLEE.format(step=1))
    assert _run(tmp_path) == ["24", "4", "True"]  # (1 + 1 + 10) * 2; no stamp yet
    assert _run(tmp_path) == ["24", "4", "False"]  # the cache kept: nothing changed
    callee.write_text(CALLEE.format(step=2))
    later = callee.stat().st_mtime + 10
    os.utime(callee, (later, later))
    assert _run(tmp_path) == ["26", "4", "True"]  # guarded: (1 + 2 + 10) * 2; plain: stale (1 + 1) * 2
    assert _run(tmp_path) == ["26", "4", "False"]


def test_the_stepper_declares_every_file_it_inlines():
    """World.advance's compiled loop inlines the wave kernel (which inlines frames_jit), the fin slew
    and divergence checks of the kernel module, and passive_callback's table index."""
    from auvsim.dynamics import stepper

    names = {p.name for p in jitcache._FILES[stepper.advance]}
    assert {"stepper.py", "waves.py", "frames_jit.py", "kernel.py", "passive_callback.py"} <= names
