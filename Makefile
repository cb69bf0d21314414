# The two commands of the README: `make run` and `make test`. Both set everything up first.
.PHONY: setup run test lint demo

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

test: setup lint
	.venv/bin/pytest -q -ra
