"""The public API is documented as numpy's is: every callable of ``feeddrive.__all__`` and of
the subpackages' ``__all__`` has a numpydoc docstring (summary, every parameter, Returns),
the main entry points carry Examples that run, and ``make docs`` (Sphinx with numpydoc)
builds the reference with warnings as errors."""

from __future__ import annotations

import doctest
import inspect
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import feeddrive as fd

DOCS = Path(__file__).resolve().parents[1] / "docs" / "api"
#: the entry points whose docstrings must hold an Examples section that runs
EXAMPLED = ("load_design", "example_path", "evaluate", "sweep", "check", "duty_cycle")


#: subpackages whose ``__all__`` callables are held to numpydoc too
SUBPACKAGES = ("design", "model", "analysis", "sweeps", "timedomain", "identify",
               "optimization", "interop", "io", "plot", "paper", "explore")


def _missing_sections(obj) -> list[str]:
    """What ``obj``'s docstring lacks of numpydoc's: its summary, a description of every
    parameter, and Returns (for a function that returns something)."""
    from numpydoc.docscrape import ClassDoc, FunctionDoc

    doc = (ClassDoc if inspect.isclass(obj) else FunctionDoc)(obj)
    out = [] if doc["Summary"] else ["summary"]
    if inspect.isfunction(obj):
        sig = inspect.signature(obj)
        documented = {n.strip() for p in doc["Parameters"] for n in p.name.split(",")}
        out += [f"parameter {p.name}" for p in sig.parameters.values()
                if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name not in documented]
        if not doc["Returns"] and sig.return_annotation not in ("None", None):
            out.append("Returns")
    return out


def _subpackage_callables():
    import importlib

    for sub in SUBPACKAGES:
        module = importlib.import_module(f"feeddrive.{sub}")
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield f"{sub}.{name}", obj


@pytest.mark.parametrize("name, obj", list(_subpackage_callables()),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_the_subpackages_public_callables_have_numpydoc_docstrings(name, obj):
    missing = _missing_sections(obj)
    assert not missing, f"{name}: {missing}"


def _public():
    for name in fd.__all__:
        obj = getattr(fd, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield name, obj


@pytest.mark.parametrize("name, obj", list(_public()), ids=lambda v: v if isinstance(v, str) else "")
def test_every_public_callable_has_a_numpydoc_docstring(name, obj):
    from numpydoc.docscrape import ClassDoc, FunctionDoc

    doc = (ClassDoc if inspect.isclass(obj) else FunctionDoc)(obj)
    assert doc["Summary"], name
    if inspect.isfunction(obj):
        params = [p for p in inspect.signature(obj).parameters.values()
                  if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
        documented = {n.strip() for p in doc["Parameters"] for n in p.name.split(",")}
        missing = [p.name for p in params if p.name not in documented]
        assert not missing, f"{name}: parameters without a description: {missing}"
        assert doc["Returns"], f"{name}: no Returns section"


@pytest.mark.parametrize("name", EXAMPLED)
def test_the_main_entry_points_have_examples_that_run(name):
    obj = getattr(fd, name)
    tests = doctest.DocTestFinder().find(obj, name, globs={})
    examples = sum(len(t.examples) for t in tests)
    assert examples >= 1, f"{name} has no Examples"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    assert runner.failures == 0 and runner.tries == examples


def test_the_api_reference_builds_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    source = tmp_path / "api"  # a copy: autosummary writes its stubs beside the sources
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns("_build", "generated"))
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                        "-d", str(tmp_path / "doctrees"), str(source), str(tmp_path / "html")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    page = (tmp_path / "html" / "generated" / "feeddrive.evaluate.html").read_text()
    assert "Parameters" in page and "Examples" in page
    pages = tmp_path / "html" / "generated"
    for name, obj in _public():  # a page of its own, or its layer's (fd.Design is design's)
        assert ((pages / f"feeddrive.{name}.html").exists()
                or (pages / f"{obj.__module__.rsplit('.', 1)[0]}.{name}.html").exists()), name
    for sub in SUBPACKAGES[:-2]:  # every layer has its page, each public name its own
        module = __import__(f"feeddrive.{sub}", fromlist=["__all__"])
        assert (pages / f"feeddrive.{sub}.html").exists(), sub
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert (pages / f"feeddrive.{sub}.{name}.html").exists(), f"{sub}.{name}"
