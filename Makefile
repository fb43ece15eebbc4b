# Aurora Borealis — two commands on a fresh machine:
#   make render   set up .venv if needed, build + install the extension, render the default scene
#   make test     set up .venv if needed and run the test suite (physics + real bpy)
# BLENDER=4.5 selects the 4.5 LTS environment (.venv45: Python 3.11, bpy 4.5, numpy 1.26).

BLENDER ?= 5.3
# Dev-only test oracles, never bundled: ppigrf (IGRF, needs pandas) checks physics/igrf.py;
# astropy (5.3 only: it needs numpy 2; offline with its bundled IERS tables) checks physics/astronomy.py.
DEV_ORACLES := ppigrf==2.1.0
# Dev-only tools, never bundled: ruff (lint; make test) and mypy (types of physics/; make test),
# configured in pyproject.toml (ruff format's settings are there too, for the one-time format). mutmut (make mutate) and matplotlib (make bench-render, bench-converge) are
# installed by their own targets.
DEV_TOOLS := ruff==0.17.7 mypy==2.4.1
# Dev-only plotting for the bench figures (docs/*.png), installed by the targets that draw them, never bundled.
PLOT_TOOLS := matplotlib==3.11.2

ifeq ($(BLENDER),5.3)
  VENV := .venv
  PYTHON_VERSION := 3.13
  REQUIREMENTS := bpy==5.3.0 colour-science==0.4.7 pytest $(DEV_ORACLES) astropy==8.0.3 $(DEV_TOOLS)
else ifeq ($(BLENDER),4.5)
  VENV := .venv45
  PYTHON_VERSION := 3.11
  # Pinned: an unpinned ppigrf pulls pandas 3 and numpy 2, which breaks bpy 4.5.
  REQUIREMENTS := bpy==4.5.15 numpy==1.26.4 pytest $(DEV_ORACLES) pandas==2.2.3 $(DEV_TOOLS)
  # colour-science's metadata asks for numpy>=2 yet runs on 4.5's numpy 1.26 (proved by the 4.5 tests).
  NODEPS_REQUIREMENTS := colour-science==0.4.7
else
  $(error BLENDER must be 5.3 or 4.5, not '$(BLENDER)')
endif

PY := $(VENV)/bin/python
STAMP := $(VENV)/.aurora-requirements
USER_RESOURCES := $(CURDIR)/.blender_user/$(BLENDER)
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' blender_manifest.toml)
ZIP := dist/aurora_borealis-$(VERSION).zip
PYTEST_ARGS ?=

.PHONY: all venv extension install render test bench bench-render bench-voxel bench-converge bench-animation bench-layer bench-landscape bench-environment mutate clean

all: test

venv: $(STAMP)

$(STAMP): Makefile
	@python_bin=$$(scripts/find_python.sh $(PYTHON_VERSION)) || exit 1; \
	if [ ! -x $(PY) ]; then echo "creating $(VENV) with $$python_bin"; "$$python_bin" -m venv $(VENV) || exit 1; fi
	$(PY) -m pip install --quiet --disable-pip-version-check $(REQUIREMENTS)
	$(if $(NODEPS_REQUIREMENTS),$(PY) -m pip install --quiet --disable-pip-version-check --no-deps $(NODEPS_REQUIREMENTS))
	@touch $@

extension: $(STAMP)
	$(PY) scripts/build_extension.py

install: extension
	BLENDER_USER_RESOURCES=$(USER_RESOURCES) $(PY) scripts/install_extension.py $(ZIP)

render: install
	BLENDER_USER_RESOURCES=$(USER_RESOURCES) $(PY) scripts/render.py --output out/aurora.png

# Lint and format check (ruff) and types of physics/ (mypy) first: they take seconds and are configured in pyproject.toml.
test: extension
	$(PY) -m ruff check --quiet .
	$(PY) -m ruff format --check --quiet .
	$(PY) -m mypy
	$(PY) -m pytest $(PYTEST_ARGS)

# Each benchmark records its figures in bench/results/; report.py regenerates the README's
# performance section from them (tests/physics/test_figures.py checks the two agree).
bench: $(STAMP)
	$(PY) bench/speed.py
	$(PY) bench/numpy_floor.py
	$(PY) bench/preview.py
	$(PY) bench/light.py
	$(PY) bench/weighting.py
	$(PY) bench/memory.py
	$(PY) bench/parallel.py --write
	$(PY) bench/vdb_write.py
	$(PY) bench/report.py

# Voxel size against image error without render noise (about 35 minutes): updates its section
# of docs/performance.md.
bench-voxel: $(STAMP)
	$(PY) bench/voxel_error.py --write

# Beam noise and voxel error at the make-render picture (960x540) against bake seconds and peak
# memory, for the default, a rayed and an overhead preset (tens of minutes): writes
# bench/results/converge.json, its section of docs/performance.md and docs/converge.png.
bench-converge: $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check $(PLOT_TOOLS)
	$(PY) bench/converge.py --fresh-frames --write

# Animation (minutes): per-frame bake time, 240 preview frames in 1 and 2 processes with the memory
# after each frame, render time per frame, and whether Cycles' object motion blur blurs volumes;
# JSON in bench/results/, the "Animation" section of docs/performance.md.
bench-animation: extension
	$(PY) bench/volume_motion_blur.py
	$(PY) bench/animation.py --write

# Cycles time against error (minutes): writes docs/performance.md and docs/render_speed.png.
# Matplotlib is a dev-only plotting tool, never bundled.
bench-render: extension
	$(PY) -m pip install --quiet --disable-pip-version-check $(PLOT_TOOLS)
	$(PY) bench/render_speed.py
	$(PY) bench/report.py

# Mutation testing of the physics core (slow, never part of make test): one module at a time
# against its own tests, results in docs/mutation.json and docs/testing.md. MODULES=physics/x.py
# picks modules; MUTATE_MINUTES caps each module's run.
MUTATE_MINUTES ?= 30
mutate: $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check mutmut==3.10.0
	$(PY) tools/mutate.py $(MODULES) --minutes-per-module $(MUTATE_MINUTES)

# The landscape's cost (minutes): render time against noise with and without the forest (and
# the star sky), the aurora's light on the snow, memory and build time for 1,000 / 10,000 trees.
# Writes bench/results/landscape.json and its section of docs/performance.md.
# On make render's camera-fitted bake a 960x540 Cycles sample takes ~5 s on two cores, so the
# recorded result is split over 20-minute runs (bench/results/landscape.json says so), e.g.:
#   LANDSCAPE_BENCH_ARGS="--scenes 'aurora only,default' --samples '' --product-samples 128,8 --light-samples 0 --trees '' --denoiser-check ''"
#   then: --scenes forest --samples '' --product-samples 128,8 --light-samples 8 --trees 1000,10000 --denoiser-check forest --merge <the first run's JSON>
LANDSCAPE_BENCH_ARGS ?=
bench-landscape: extension
	$(PY) bench/landscape.py $(LANDSCAPE_BENCH_ARGS)

# The aurora's environment image (about 2 minutes): its cost against its light's error on the default
# scene, bench/results/environment_light.json and its section of docs/performance.md.
bench-environment: extension
	$(PY) bench/environment_light.py

# The aurora layer against Cycles: time against error at 480x270 and 960x540, and a 48-frame drifting
# arc at 960x540 (about 30 minutes on two cores): bench/results/layer_*.json, a docs/performance.md section.
# The 960x540 reference renders take ~12 min each here: each is its own run (--stage), kept in
# LAYER_RENDERS, and the size's run reads them. --bake camera: the same on the product's camera-fitted
# field-aligned bake (what make render renders; bench/results/layer_speed_camera.json).
LAYER_RENDERS ?= /tmp/aurora-layer-renders
bench-layer: extension
	$(PY) bench/layer_speed.py --sizes 480x270 --reference 384 --samples 1,2,4,8,16,32,64
	$(PY) bench/layer_speed.py --sizes 960x540 --reference 384 --reference-seeds 101 --renders $(LAYER_RENDERS) --stage
	$(PY) bench/layer_speed.py --sizes 960x540 --reference 384 --reference-seeds 202 --renders $(LAYER_RENDERS) --stage
	$(PY) bench/layer_speed.py --sizes 960x540 --reference 384 --samples 1,2,4,8,16,32,128 --renders $(LAYER_RENDERS) --merge
	$(PY) bench/layer_speed.py --bake camera --sizes 480x270 --reference 256 --samples 1,2,4,8,16,32 --subdivisions 1,2 --merge
	$(PY) bench/layer_speed.py --bake camera --sizes 960x540 --reference 128 --reference-seeds 101 --renders $(LAYER_RENDERS)-camera --stage
	$(PY) bench/layer_speed.py --bake camera --sizes 960x540 --reference 128 --reference-seeds 202 --renders $(LAYER_RENDERS)-camera --stage
	$(PY) bench/layer_speed.py --bake camera --sizes 960x540 --reference 128 --samples 1,2,4,8,16,32 --subdivisions 1,2 \
		--renders $(LAYER_RENDERS)-camera --merge
	$(PY) bench/layer_sequence.py --frames 48 --layer-frames 48 --cycles-frames 2 --real-time --shutter 0.02
	$(PY) bench/layer_sequence.py --frames 8 --layer-frames 8 --cycles-frames 1 --size 480x270 --quality preview \
		--result bench/results/layer_sequence_timelapse.json
	$(PY) bench/layer_framed.py --sizes 480x270,960x540
	$(PY) bench/layer_crosscheck.py --size 192x108 --fisheye 128 --samples 256
	$(PY) bench/layer_speed.py --doc-only

clean:
	rm -rf dist out .blender_user .pytest_cache
