# Convenience targets; each runs commands of the README.
.PHONY: install test test-all lint docs reproduce reproduce-issue11 regenerate bench

install:
	python3 -m venv .venv && .venv/bin/pip install -q -e ".[test,distributed]"

test: install
	.venv/bin/python -m pytest

# ruff and mypy, as .ci/run runs them (config in pyproject.toml; .pre-commit-config.yaml too)
lint: install
	.venv/bin/ruff check smcgen tests benchmarks
	.venv/bin/mypy
	.venv/bin/smcgen regenerate --check

# the documentation site in site/ (open site/index.html): user guide from docs/*.md, API
# reference from the docstrings, the tutorial executed; warnings (a broken link or anchor,
# a cell that raises) are errors
docs: install
	.venv/bin/pip install -q -e ".[docs]"
	NO_MKDOCS_2_WARNING=1 .venv/bin/mkdocs build --strict

# also the tests marked `slow`
test-all: install
	.venv/bin/python -m pytest -m "slow or not slow"

# every thesis scenario of every shipped model: reports/NAME/{metrics.md,metrics.json,fig*.png}
reproduce: install
	for m in models/*.yaml; do \
	  n=$$(basename $$m .yaml); \
	  if grep -q '^scenarios:' $$m; then .venv/bin/smcgen simulate $$m --out reports/$$n || exit 1; fi; \
	done
	for n in ch3_cstr ch4_vdv_nonisothermal; do \
	  .venv/bin/smcgen montecarlo models/$$n.yaml --samples 10000 --no-progress \
	    --out reports/$$n/montecarlo || exit 1; \
	done

# issue 11 acceptance: tables on stdout, plots and model copies in reports/issue11, then the
# criteria asserted (tests/e2e/test_issue11_acceptance.py; failing ones are strict xfails)
reproduce-issue11: install
	.venv/bin/python benchmarks/bench_issue11_acceptance.py --out reports/issue11
	.venv/bin/python -m pytest -m slow -rxX tests/e2e/test_issue11_acceptance.py

# rewrite generated/ after changing smcgen's model, analysis, synthesis or codegen code
regenerate: install
	.venv/bin/smcgen regenerate

bench: install
	.venv/bin/python benchmarks/bench_ch3.py
	.venv/bin/python benchmarks/bench_ch5_montecarlo.py
	.venv/bin/python benchmarks/bench_analysis_scaling.py
	.venv/bin/python benchmarks/bench_montecarlo_parallel.py
	.venv/bin/python benchmarks/bench_compiled_baselines.py
