# impetus_ros: `make demo` and `make test` both set up .venv from the pinned files first.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PIP     := $(VPY) -m pip --disable-pip-version-check -q
PYTEST_ARGS ?=

.PHONY: venv test demo bench freeze clean

venv: $(STAMP)

# Recreate the environment only when it is missing or the pinned requirements changed.
$(STAMP): requirements.txt constraints.txt setup.py package.xml
	@echo "==> setting up $(VENV) (pinned: requirements.txt, constraints.txt)"
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(PIP) install -r requirements.txt -c constraints.txt
	$(PIP) install --no-deps --no-build-isolation -e .
	@# setup.cfg puts console scripts where ros2 run looks (lib/impetus_ros); link them onto the venv's PATH too.
	@for s in $(VENV)/lib/impetus_ros/*; do ln -sf ../lib/impetus_ros/$$(basename $$s) $(VENV)/bin/; done
	@touch $@

test: venv
	$(VPY) -m pytest $(PYTEST_ARGS)

demo: venv
	$(VPY) -m impetus_ros.demo

bench: venv
	$(VPY) -m impetus_ros.bench.throughput
	$(VPY) -m impetus_ros.bench.stability

freeze:
	$(VPY) -m pip freeze --exclude-editable | grep -v '^impetus' > constraints.txt

clean:
	rm -rf $(VENV) build install log output *.egg-info
