# impetus_ros: `make demo` and `make test` both set up .venv from the pinned files first.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PIP     := $(VPY) -m pip --disable-pip-version-check -q
PYTEST_ARGS ?=

# The tests that step Worlds or launch kernels: `make test-gpu` runs them on a CUDA device.
PHYSICS_TESTS := $(addprefix test/test_,$(addsuffix .py,\
	body_release bucket_grid cell_order cloud_device collider_shapes colliders control_sphere_api \
	energy_momentum friction_rolling grids impacts_and_release neighbour_list particle_sums piles \
	precision_stages restitution rigid_bodies stability stability_matrix step_graphs))
GPU     ?= cuda:0

.PHONY: venv lint test test-gpu demo bench freeze clean

venv: $(STAMP)

# Recreate the environment only when it is missing or the pinned requirements changed.
$(STAMP): requirements.txt constraints.txt setup.py package.xml
	@echo "==> setting up $(VENV) (pinned: requirements.txt, constraints.txt)"
	@test -x $(VPY) || { echo "==> creating $(VENV) with $(PY)"; $(PY) -m venv $(VENV); }
	@# pip -q prints nothing while it downloads: say what each step is doing and how long it takes
	@echo "==> installing the pinned packages (warp-lang, ROS 2 Jazzy wheels, numpy, ...): the first install downloads them all and takes minutes"
	$(PIP) install -r requirements.txt -c constraints.txt
	@echo "==> installing impetus_ros itself (editable)"
	$(PIP) install --no-deps --no-build-isolation -e .
	@echo "==> linking the console scripts into $(VENV)/bin"
	@# setup.cfg puts console scripts where ros2 run looks (lib/impetus_ros); link them onto the venv's PATH too.
	@for s in $(VENV)/lib/impetus_ros/*; do ln -sf ../lib/impetus_ros/$$(basename $$s) $(VENV)/bin/; done
	@touch $@

# Rules in ruff.toml: bugs (unused and undefined names, bad statements), not formatting.
lint: venv
	$(VPY) -m ruff check .

test: venv lint
	$(VPY) -m pytest $(PYTEST_ARGS)

# The physics tests on a GPU (GPU=cuda:1 picks another): every kernel must also run on CUDA.
# --device reaches the tests' make_world/device fixtures; the variable reaches the rest.
test-gpu: venv
	IMPETUS_TEST_DEVICE=$(GPU) $(VPY) -m pytest --device $(GPU) $(PYTEST_ARGS) $(PHYSICS_TESTS)

demo: venv
	$(VPY) -m impetus_ros.demo

bench: venv
	$(VPY) -m impetus_ros.bench.throughput
	$(VPY) -m impetus_ros.bench.stability

freeze:
	$(VPY) -m pip freeze --exclude-editable | grep -v '^impetus' > constraints.txt

clean:
	rm -rf $(VENV) build install log output *.egg-info
