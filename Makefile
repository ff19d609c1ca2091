PYTHON ?= python3

.PHONY: demo test install install-test lint bench

install:
	$(PYTHON) -m pip install -q -e .

install-test:
	$(PYTHON) -m pip install -q -e ".[test]"

demo: install
	$(PYTHON) -m feeddrive demo

test: install-test
	$(PYTHON) -m ruff check src tests benchmarks
	$(PYTHON) -m pytest

lint:
	$(PYTHON) -m ruff check src tests benchmarks

bench: install-test
	$(PYTHON) -m pip install -q -e ".[test,bench]"
	$(PYTHON) benchmarks/bench_evaluate.py
