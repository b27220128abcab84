# Convenience targets; each is one command of the README.
.PHONY: install test test-all

install:
	python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]"

test: install
	.venv/bin/python -m pytest

# also the slow Monte-Carlo / full-reproduction tests (marked `slow`)
test-all: install
	.venv/bin/python -m pytest -m "slow or not slow"
