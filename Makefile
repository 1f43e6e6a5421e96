# Two entry points, each self-installing into ./.venv:
#   make run   - the main job on the paper's scenario
#   make test  - the whole test suite
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv install run launch test bench figures clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# A non-editable install, so the ament index entries land in the venv prefix
# exactly as a ros2 run on a full ROS install expects them.
install: $(PY)
	rm -rf build  # a stale build/lib would be installed beside the current modules
	$(PY) -m pip install -q '.[test]'

run: install
	$(VENV)/bin/swarmnav launch --out results.json --trace trace.jsonl --figure mission.png

run-inprocess: install
	$(VENV)/bin/swarmnav run --out results.json --trace trace.jsonl --figure mission.png

test: install
	$(PY) -m pytest -q tests

bench: install
	$(VENV)/bin/swarmnav bench

figures: install
	$(VENV)/bin/swarmnav figures --out docs/figures

clean:
	rm -rf $(VENV) build *.egg-info
