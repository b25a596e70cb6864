"""The house rules: stages import only stages below them, no import cycles, torch only where it belongs.

Read from the source with `ast` (nothing is imported), so that a violation is named
by file and line.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: the pipeline's stages, lowest first; a module may import its own stage and those listed before it
LAYERS = [
    "auvsim.jitcache",
    "auvsim.frames",
    "auvsim.frames_jit",
    "auvsim.mujoco_c",  # MuJoCo's C functions for compiled code (the stepper, the DVL's beams)
    "auvsim.rng",
    "auvsim.jsonio",
    "auvsim.tomlio",
    "auvsim.console",
    "auvsim.memory",
    "auvsim.checks",
    "auvsim.vehicles",
    "auvsim.sensors",
    "auvsim.environment",
    "auvsim.dynamics",
    "auvsim.guidance",
    "auvsim.data",
    # generation within auvsim.data, in data-flow order: a trajectory stored, batches simulated, a
    # batch written, batches on workers, the whole run, its command line
    "auvsim.data.store",
    "auvsim.data.batches",
    "auvsim.data.writers",
    "auvsim.data.workers",
    "auvsim.data.generate",
    "auvsim.data.generate_cli",
    "auvsim.estimation",
    "auvsim.calibration",
    "auvsim.importers",
    "auvsim.navigation",
    "auvsim.stress",
    "auvsim.pictures",
    "auvsim.training",
    "auvsim.cli",
    "train",  # the design card's entry to auvsim.training
    "experiments",  # the tools that write docs/
    "experiments.pd0_example",
]  # the worked example drives the auvsim command
#: torch is imported only in these stages
TORCH = ("auvsim.estimation", "auvsim.training", "train", "experiments")


def _modules():
    for p in sorted(q for d in ("auvsim", "train", "experiments") for q in (ROOT / d).rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("").parts
        name = ".".join(rel[:-1] if rel[-1] == "__init__" else rel)
        yield name, p


def _imports(name: str, path: Path):
    """(line, imported module) for every auvsim/train/experiments import of one module, relative ones resolved."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                yield node.lineno, f"{target}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def _layer(module: str) -> int | None:
    best = None
    for i, prefix in enumerate(LAYERS):
        if module == prefix or module.startswith(prefix + "."):
            best = i
    return best


def test_every_module_belongs_to_a_stage():
    orphans = [n for n, _ in _modules() if n != "auvsim" and _layer(n) is None]
    assert not orphans, f"modules outside every stage of LAYERS: {orphans}"


def test_no_upward_imports():
    bad = []
    for name, path in _modules():
        own = _layer(name)
        for line, target in _imports(name, path):
            layer = _layer(target)
            if own is not None and layer is not None and layer > own:
                bad.append(f"{path.relative_to(ROOT)}:{line} ({LAYERS[own]}) imports {target} ({LAYERS[layer]})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_import_cycles_between_modules():
    names = dict(_modules())
    graph = {}
    for name, path in names.items():
        deps = set()
        for _, target in _imports(name, path):
            while target and target not in names:  # from pkg import attr -> pkg
                target = target.rpartition(".")[0]
            if target and target != name and target != "auvsim":
                deps.add(target)
        graph[name] = deps
    state, stack, cycles = {}, [], []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in graph[n]:
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d) :] + [d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_torch_only_in_estimation_and_training():
    bad = [
        f"{p.relative_to(ROOT)}:{line}"
        for n, p in _modules()
        for line, t in _imports(n, p)
        if t.split(".")[0] == "torch" and not n.startswith(TORCH)
    ]
    assert not bad, f"torch imported outside {TORCH}: {bad}"


def test_the_rule_can_fail(tmp_path):
    """The checker itself: a sensor importing the dataset generator is an upward import."""
    f = tmp_path / "probe.py"
    f.write_text("from auvsim.data.generate import generate\nimport torch\n")
    found = list(_imports("auvsim.sensors.probe", f))
    assert [t for _, t in found] == ["auvsim.data.generate.generate", "torch"]
    assert _layer(found[0][1]) > _layer("auvsim.sensors.probe")


def test_reading_a_dataset_imports_no_simulator():
    """The reader, windows and labels are what analysis code imports: no MuJoCo, numba or torch."""
    import subprocess
    import sys

    code = (
        "import sys, auvsim.data.reader, auvsim.data.windows, auvsim.data.labels;"
        "print(sorted(m for m in ('mujoco', 'numba', 'torch') if m in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout
