# The project's own virtual environment: nothing is installed into the Python on PATH (an
# externally managed one refuses it; another would change the user's own environment). It
# sees that Python's packages (--system-site-packages), so what is already there is not
# downloaded again. PYTHON=... picks another interpreter, VENV=... another folder.
VENV ?= .venv
PYTHON ?= $(VENV)/bin/python

.PHONY: demo test install install-test lint bench docs

$(VENV)/bin/python:
	python3 -m venv --system-site-packages $(VENV)

install: $(VENV)/bin/python
	$(PYTHON) -m pip install -q -e .

install-test: $(VENV)/bin/python
	$(PYTHON) -m pip install -q -e ".[test]"
	@# the explorer's browser test drives Debian's chromium; without it that one test is skipped
	-@command -v chromium >/dev/null 2>&1 || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
		apt-get install -y -qq chromium) >/dev/null 2>&1 || echo "chromium not installed: the browser test is skipped"

demo: install
	$(PYTHON) -m feeddrive demo

test: install-test
	$(PYTHON) -m ruff check src tests benchmarks tools
	$(PYTHON) -m pytest

lint:
	$(PYTHON) -m ruff check src tests benchmarks tools

docs: $(VENV)/bin/python
	$(PYTHON) -m pip install -q -e ".[docs]"
	$(PYTHON) -m sphinx -W --keep-going -q -b html docs/api docs/api/_build/html
	@echo "the API reference: docs/api/_build/html/index.html"

bench: install-test
	$(PYTHON) -m pip install -q -e ".[test,bench]"
	$(PYTHON) benchmarks/bench_evaluate.py
