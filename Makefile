# dexshare: `make demo` (the main job) and `make test` (the suite) on a fresh machine; both install first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-slow test-lerobot lint typecheck clean

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# requirements.lock pins the whole resolved set; torch==2.13.0 takes the local CPU wheel. Every extra
	# (pyproject.toml: vision, sim, datasets, viz, hands) is installed: the suite tests every layer and hand.
	$(BIN)/pip install --quiet -c requirements.lock -e '.[all,dev]'
	# mediapipe pulls opencv-contrib-python, which shares the cv2/ folder with opencv-python-headless:
	# reinstall the headless build last so that cv2 is deterministically the headless one.
	$(BIN)/pip install --quiet --no-deps --force-reinstall -c requirements.lock opencv-python-headless
	$(BIN)/python -c "import dexshare, pinocchio, placo, torch, mujoco, mediapipe, cv2, meshcat, yourdfpy, ghand, gymnasium_robotics, orca_arm"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/dexshare demo

test: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m "not slow"

test-slow: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m slow

# The real lerobot package loading (and appending to) a dexshare dataset, in its own venv: lerobot 0.4.4 pins
# torch<2.11 (installed --no-deps over the local torch 2.13 CPU wheel); see README "Datasets".
test-lerobot: $(STAMP)
	test -x .venv-lerobot/bin/python || $(PYTHON) -m venv .venv-lerobot
	.venv-lerobot/bin/pip install --quiet -r tests/lerobot_check.requirements.txt
	.venv-lerobot/bin/pip install --quiet --no-deps lerobot==0.4.4
	$(BIN)/python -m pytest -q -m slow tests/test_dataset_lerobot.py

lint: $(STAMP)
	$(BIN)/ruff check dexshare tests examples robots
	$(BIN)/ruff format --check dexshare tests examples robots

typecheck: $(STAMP)
	$(BIN)/mypy

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
