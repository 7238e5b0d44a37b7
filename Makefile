# make demo: the main job (ROS nodes over DDS, step table, plot). make test: all tests.
# Both create .venv on first use and install the package with its ROS 2 wheels.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test bench docs plant clean

$(STAMP): setup.py setup.cfg package.xml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[ros,fem,test]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m inertial_slider_ros.demo

test: $(STAMP)
	$(PY) -m pytest -q -p no:cacheprovider tests

bench: $(STAMP)
	$(PY) benchmarks/realtime.py
	$(PY) benchmarks/accuracy.py

docs: $(STAMP)
	$(PY) -m inertial_slider_ros.docs

plant: $(STAMP)
	$(VENV)/bin/inertial-slider fem --mesh paper --output config/plant_fem.yaml

clean:
	rm -rf $(VENV) build install log *.egg-info
