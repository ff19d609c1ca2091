PYTHON ?= python3

.PHONY: demo test install install-test lint bench docs

install:
	$(PYTHON) -m pip install -q -e .

install-test:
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

docs:
	$(PYTHON) -m pip install -q -e ".[docs]"
	$(PYTHON) -m sphinx -W --keep-going -q -b html docs/api docs/api/_build/html
	@echo "the API reference: docs/api/_build/html/index.html"

bench: install-test
	$(PYTHON) -m pip install -q -e ".[test,bench]"
	$(PYTHON) benchmarks/bench_evaluate.py
