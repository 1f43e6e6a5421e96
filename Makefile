# Two entry points, each self-installing into ./.venv (again only when a source file changed):
#   make run   - the main job: the mission of the paper's §5 as a ROS 2 system, at the defaults
#   make test  - the whole test suite
# make install reinstalls whatever changed.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# What the installed package is built from: a change to any of these reinstalls.
SOURCES := pyproject.toml README.md $(shell find swarmnav sensor_agent robot_navigator world_sim msgs_json resource -type f \
             ! -name '*.pyc' ! -path '*/__pycache__/*' 2>/dev/null)

.PHONY: venv install run run-inprocess test bench figures clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# A non-editable install, so the ament index entries land in the venv prefix
# exactly as a ros2 run on a full ROS install expects them.
$(STAMP): $(SOURCES) | $(PY)
	rm -rf build  # a stale build/lib would be installed beside the current modules
	$(PY) -m pip install -q '.[test]'
	touch $(STAMP)

install:
	rm -f $(STAMP)
	$(MAKE) --no-print-directory $(STAMP)

run: $(STAMP)
	$(VENV)/bin/swarmnav launch --out results.json --trace trace.jsonl --figure mission.png

run-inprocess: $(STAMP)
	$(VENV)/bin/swarmnav run --out results.json --trace trace.jsonl --figure mission.png

test: $(STAMP)
	$(PY) -m pytest -q tests

bench: $(STAMP)
	$(VENV)/bin/swarmnav bench

figures: $(STAMP)
	$(VENV)/bin/swarmnav figures --out docs/figures

clean:
	rm -rf $(VENV) build *.egg-info
