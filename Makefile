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

# The real lerobot package in its own venv: lerobot 0.4.4 pins torch<2.11 (installed --no-deps over the local
# torch 2.13 CPU wheel; see docs/datasets.md), with dexshare and its LeRobot plugins (integrations/lerobot/,
# docs/lerobot.md). dexshare's pins come from requirements.lock except the three lerobot's own set (packaging,
# torch, fsspec). The .pth lets torchvision import without its CUDA ops (integrations/lerobot/_dexshare_torchvision_cpu.py).
LEROBOT_VENV := .venv-lerobot
LEROBOT_BIN  := $(LEROBOT_VENV)/bin
test-lerobot: $(STAMP)
	test -x $(LEROBOT_BIN)/python || $(PYTHON) -m venv $(LEROBOT_VENV)
	$(LEROBOT_BIN)/pip install --quiet -r tests/lerobot_check.requirements.txt -r integrations/lerobot/requirements.txt
	$(LEROBOT_BIN)/pip install --quiet --no-deps lerobot==0.4.4
	grep -v -E '^(packaging|torch|fsspec)==' requirements.lock > $(LEROBOT_VENV)/constraints.txt
	$(LEROBOT_BIN)/pip install --quiet -c $(LEROBOT_VENV)/constraints.txt -e '.[vision,sim,datasets]'
	$(LEROBOT_BIN)/pip install --quiet --no-deps --force-reinstall -c requirements.lock opencv-python-headless
	$(LEROBOT_BIN)/pip install --quiet --no-deps -e integrations/lerobot/lerobot_robot_dexshare \
		-e integrations/lerobot/lerobot_teleoperator_dexshare
	site=$$($(LEROBOT_BIN)/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])') && \
		cp integrations/lerobot/_dexshare_torchvision_cpu.py "$$site/" && \
		echo "import _dexshare_torchvision_cpu" > "$$site/_dexshare_torchvision_cpu.pth"
	$(LEROBOT_BIN)/python -c "import lerobot.scripts.lerobot_record, lerobot_robot_dexshare, lerobot_teleoperator_dexshare"
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m slow tests/test_dataset_lerobot.py tests/test_lerobot_plugins.py

lint: $(STAMP)
	$(BIN)/ruff check dexshare tests examples robots integrations
	$(BIN)/ruff format --check dexshare tests examples robots integrations

typecheck: $(STAMP)
	$(BIN)/mypy

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
