"""The package's shape: imports run one way through the layers, the core stays free of the
CLI's and the figures' libraries, every module says what it makes public, and the public face
is documented in numpydoc sections."""

from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import feeddrive as fd

PACKAGE = Path(fd.__file__).parent
MODULES = sorted(PACKAGE.rglob("*.py"))

#: layer -> the layers it may import (top-level modules errors, _version and _compiling are open to all)
ALLOWED = {
    "design": set(),
    "model": {"design"},
    "analysis": {"design", "model"},
    "sweeps": {"design", "model", "analysis"},
    "timedomain": {"design", "model", "analysis"},
    "identify": {"design", "model", "analysis", "timedomain"},
    "optimization": {"design", "model", "analysis"},
    "interop": {"design", "model", "analysis"},
    "io": {"design", "model", "analysis", "sweeps", "timedomain", "identify", "optimization", "plot",
           "paper"},
    "plot": {"design", "model", "analysis", "sweeps", "timedomain", "identify"},
    "paper": {"design", "model", "analysis", "sweeps", "timedomain", "identify"},
    "cli": {"design", "model", "analysis", "sweeps", "timedomain", "identify", "optimization",
            "interop", "io", "plot", "paper", "explore"},
    "explore": {"design", "model", "analysis", "sweeps", "timedomain", "identify",
                "optimization", "interop", "io", "plot", "paper"},
    # the background compile of a first run (feeddrive._compiling) runs the core's kernels
    "_warmup": {"design", "model", "analysis", "sweeps", "timedomain"},
}
FOUNDATION = {"errors", "_version", "_compiling", "_compiled"}
CORE = ("design", "model", "analysis")
PRESENTATION = ("typer", "rich", "matplotlib", "click")


def _name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every module imported anywhere in ``path`` (absolute names), with its line."""
    name = _name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            out.append((module, node.lineno))
            # "from . import x" imports the submodule x
            out += [(f"{module}.{a.name}", node.lineno) for a in node.names
                    if (PACKAGE.parent / module.replace(".", "/") / a.name).exists()
                    or (PACKAGE.parent / f"{module.replace('.', '/')}/{a.name}.py").exists()]
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "feeddrive" else None


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _name(p))
def test_imports_run_one_way(path):
    own = _layer(_name(path))
    for module, line in _imports(path):
        if module == "feeddrive" and _name(path) != "feeddrive.__main__":
            pytest.fail(f"{_name(path)}:{line} imports the package's __init__")
        target = _layer(module)
        if target is None or own in (None, "__main__") or target == own or target in FOUNDATION:
            continue
        assert target in ALLOWED[own], f"{_name(path)}:{line} imports {module} ({own} -> {target})"


@pytest.mark.parametrize("layer", CORE)
def test_no_two_modules_of_a_core_layer_import_each_other(layer):
    """Within design, model and analysis the modules' imports (at the top or inside a
    function) form no circle: model/mechanics.py and model/sizing.py read the axis's shared
    quantities from model/axis.py and the cycle's loads from model/loads.py."""
    graph = {}
    for path in MODULES:
        name = _name(path)
        if _layer(name) == layer and path.name != "__init__.py":
            graph[name] = {m for m, _ in _imports(path) if _layer(m) == layer and m != name
                           and not m.endswith(f".{layer}") and m != f"feeddrive.{layer}"}
    state: dict[str, int] = {}

    def visit(node, trail):
        if state.get(node) == 1:
            pytest.fail("import circle: " + " -> ".join(trail[trail.index(node):] + [node]))
        if state.get(node) == 2 or node not in graph:
            return
        state[node] = 1
        for nxt in sorted(graph[node]):
            visit(nxt, trail + [node])
        state[node] = 2

    for node in sorted(graph):
        visit(node, [])
    assert len(graph) >= 5


@pytest.mark.parametrize("path", [p for p in MODULES if _layer(_name(p)) in CORE],
                         ids=lambda p: _name(p))
def test_the_core_imports_no_presentation_library(path):
    for module, line in _imports(path):
        assert module.split(".")[0] not in PRESENTATION, f"{_name(path)}:{line} imports {module}"


@pytest.mark.parametrize(("library", "layer"), [("pymoo", "optimization"),
                                              ("control", "interop"), ("panel", "explore")])
def test_an_optional_library_is_imported_by_its_layer_alone(library, layer):
    for path in MODULES:
        if _layer(_name(path)) == layer:
            continue
        for module, line in _imports(path):
            assert module.split(".")[0] != library, f"{_name(path)}:{line} imports {module}"


def test_numba_is_imported_by_the_compiled_kernels_alone():
    """Each layer's compiled kernel is its private ``_kernel`` module (analysis': a package),
    which says whether numba is there (``AVAILABLE``): where it is absent, the numpy stages
    run. Besides them only the shared ``feeddrive._compiled`` step imports numba."""
    kernels = []
    for path in MODULES:
        imports = [module for module, _ in _imports(path) if module.split(".")[0] == "numba"]
        if _name(path).endswith("._kernel"):
            kernels.append(_name(path))
            assert "AVAILABLE = " in path.read_text(), _name(path)
        elif _name(path) != "feeddrive._compiled":
            assert not imports, f"{_name(path)} imports {imports}"
    assert sorted(kernels) == ["feeddrive.analysis._kernel", "feeddrive.timedomain._kernel"]


def test_importing_the_package_does_not_load_pymoo():
    code = ("import sys, feeddrive; print('pymoo' in sys.modules, 'control' in sys.modules, "
            "'panel' in sys.modules, callable(feeddrive.optimize), callable(feeddrive.explore))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.split() == ["False", "False", "False", "True", "True"], r.stderr


def test_no_module_picks_a_backend():
    """The files are drawn on Figures of their own (io), so nothing needs pyplot's backend."""
    for path in MODULES:
        assert "matplotlib.use(" not in path.read_text(), _name(path)


#: calls that write a file: they belong to io (and the sweep stores), never to the CLI
_WRITERS = re.compile(r"\.(write_text|write_bytes|savefig|to_netcdf|to_zarr)\(|np\.savetxt\(")


def test_the_cli_writes_no_file_itself():
    for path in MODULES:
        if _layer(_name(path)) == "cli":
            found = _WRITERS.search(path.read_text())
            assert found is None, f"{_name(path)} writes a file ({found.group(0)}): use io"


def _public_definitions(tree: ast.Module) -> set[str]:
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return {n for n in names if not n.startswith("_")}


@pytest.mark.parametrize("path", [p for p in MODULES if p.name != "__main__.py"],
                         ids=lambda p: _name(p))
def test_every_module_lists_what_it_makes_public(path):
    tree = ast.parse(path.read_text())
    listed = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                 for t in node.targets):
            listed = set(ast.literal_eval(node.value))
    assert listed is not None, f"{_name(path)} has no __all__"
    unlisted = _public_definitions(tree) - listed - {"__all__"}
    assert not unlisted, f"{_name(path)}: public but not in __all__: {sorted(unlisted)}"
    module = __import__(_name(path), fromlist=["_"])
    missing = [n for n in listed if not hasattr(module, n)]
    assert not missing, f"{_name(path)}: __all__ names what it does not define: {missing}"


def test_importing_and_evaluating_loads_no_cli_or_figure_library():
    code = ("import sys, feeddrive as fd; "
            "d = fd.load_design(sys.argv[1]); fd.evaluate(d); "
            "fd.sweep(d, {'controller.kp': [100.0, 200.0]}); "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            f"{PRESENTATION!r}))")
    r = subprocess.run([sys.executable, "-c", code, str(PACKAGE / "examples" /
                                                         "xy_table_lower_axis.toml")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""


def _sections(doc: str) -> dict[str, list[str]]:
    """numpydoc sections of a docstring: title -> its lines."""
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, list[str]] = {}
    current = None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and re.fullmatch(r"-{3,}", lines[i + 1].strip()):
            current = line.strip()
            out[current] = []
        elif current is not None and not re.fullmatch(r"-{3,}", line.strip()):
            out[current].append(line)
    return out


FUNCTIONS = [n for n in fd.__all__ if inspect.isfunction(getattr(fd, n))]


@pytest.mark.parametrize("name", FUNCTIONS)
def test_public_functions_have_numpydoc_sections(name):
    func = getattr(fd, name)
    sections = _sections(func.__doc__ or "")
    assert "Returns" in sections, f"fd.{name} has no Returns section"
    params = [p for p in inspect.signature(func).parameters]
    if params:
        assert "Parameters" in sections, f"fd.{name} has no Parameters section"
        documented = []
        for line in sections["Parameters"]:
            m = re.match(r"^(\w+(?:, \w+)*) :", line)
            if m:
                documented += m.group(1).split(", ")
        assert documented == params, f"fd.{name}: documents {documented}, takes {params}"


def test_public_classes_are_documented():
    for name in fd.__all__:
        obj = getattr(fd, name)
        if inspect.isclass(obj):
            assert obj.__doc__ and len(obj.__doc__.strip()) > 20, name


def test_docstrings_point_inside_the_repository():
    for path in MODULES:
        text = path.read_text()
        assert "MODEL.md" not in text and "DESIGN.md" not in text, _name(path)


def test_the_package_and_the_json_writer_import_light():
    """`import feeddrive` loads none of xarray, scipy, pint or pydantic (its names load on
    first use), and the JSON writer, which every command uses, no plotting or scipy.signal."""
    import subprocess
    import sys

    code = ("import sys, feeddrive; heavy = [m for m in ('xarray', 'scipy', 'pint', 'pydantic',"
            " 'matplotlib') if m in sys.modules]; import feeddrive.io.jsonout; "
            "drawn = [m for m in ('matplotlib', 'scipy.signal', 'feeddrive.plot') "
            "if m in sys.modules]; print(heavy, drawn); "
            "assert callable(feeddrive.evaluate) and feeddrive.METRICS['life_h'][0] == 'h'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[] []"


def test_fd_explore_is_the_function_after_its_subpackage_is_imported():
    """`feeddrive.explore` is both a subpackage and fd's function: importing the subpackage's
    modules must not leave the module where the function is."""
    import inspect

    import feeddrive as fd
    import feeddrive.explore.state  # noqa: F401

    assert inspect.isfunction(fd.explore) and fd.explore.__module__ == "feeddrive.explore"
