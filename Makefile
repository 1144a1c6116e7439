# make test  -- create .venv, install the package with its test extra, run the tests
# make run   -- run the default scenario (ur5-hd simulate) into runs/
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

.PHONY: install test run
install: $(VENV)/.installed

test: install
	MUJOCO_GL=egl $(PY) -m pytest -n auto --dist loadfile

run: install
	$(VENV)/bin/ur5-hd simulate
