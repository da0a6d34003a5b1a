# dexshare: `make demo` (the main job) and `make test` (the suite) on a fresh machine; both install first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-slow lint typecheck clean

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# requirements.lock pins the whole resolved set; torch==2.13.0 takes the local CPU wheel.
	$(BIN)/pip install --quiet -c requirements.lock -e '.[dev]'
	# mediapipe pulls opencv-contrib-python, which shares the cv2/ folder with opencv-python-headless:
	# reinstall the headless build last so that cv2 is deterministically the headless one.
	$(BIN)/pip install --quiet --no-deps --force-reinstall -c requirements.lock opencv-python-headless
	$(BIN)/python -c "import dexshare, pinocchio, placo, torch, mujoco, mediapipe, cv2, meshcat, yourdfpy"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/dexshare demo

test: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m "not slow"

test-slow: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m slow

lint: $(STAMP)
	$(BIN)/ruff check dexshare tests examples robots
	$(BIN)/ruff format --check dexshare tests examples robots

typecheck: $(STAMP)
	$(BIN)/mypy

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
