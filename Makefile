# The two commands of the README: `make run` and `make test`. Both set everything up first.
.PHONY: setup run test test-all lint demo

export MUJOCO_GL ?= egl

setup:
	@bash scripts/setup.sh

# The main job on the embedded default: the service (API, job runner, dashboard) on loopback,
# simulation + oracle backend + SQLite in ./.motormind.
run: setup
	.venv/bin/motormind serve

# One headless oracle episode, for a quick look without the service.
demo: setup
	.venv/bin/motormind run put_ketchup_in_basket --backend oracle --seed 0

lint: setup
	.venv/bin/ruff check harness sim hardware server web tests bench
	.venv/bin/mypy

# The suite without the sweeps (tests marked `sweep`, deselected in pyproject.toml): every task,
# route and ablation still runs at least once. The 15 slowest tests are listed at the end.
test: setup lint
	.venv/bin/pytest -q -ra --durations=15

# Everything, the sweeps over many seeds and configurations included.
test-all: setup lint
	.venv/bin/pytest -q -ra --durations=15 -m ""
