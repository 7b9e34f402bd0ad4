# make demo | make test | make test-all | make extension | make bench | make bench-peer | make bench-farm | make bench-scatter | make accuracy | make docs | make html-shot
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint extension docs bench bench-peer libllvm bench-farm bench-scatter accuracy html-shot test-all clean

BLENDER_EXT = $(PY) tools/blender_ext.py

$(STAMP): requirements.txt
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || \
	  { echo "bpy 5.0.1 needs Python 3.11: set PYTHON=/path/to/python3.11"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) tools/check_bpy.py
	touch $@

demo: $(STAMP)
	$(PY) -m addon demo --out out

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

test: lint
	$(PY) tools/check_bpy.py
	$(PY) -m pytest

BENCH_VENV := .venv-bench

$(BENCH_VENV)/.installed: requirements-bench.txt
	$(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements-bench.txt
	@$(BENCH_VENV)/bin/python -c 'import open3d' || \
	  { echo "import open3d failed: on Debian, apt-get install -y libusb-1.0-0"; exit 1; }
	@$(BENCH_VENV)/bin/python -c 'import mitsuba' || { echo "import mitsuba failed"; exit 1; }
	touch $@

# Mitsuba's llvm_ad_rgb variant loads libLLVM at run time: Debian's libllvm15, installed
# here when missing and make runs as root (as .ci/run installs its packages), else named;
# DRJIT_LIBLLVM_PATH set in the environment names another libLLVM and skips the check.
libllvm:
	@[ -n "$$DRJIT_LIBLLVM_PATH" ] || ldconfig -p | grep -q 'libLLVM-15\.so' || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing libllvm15 (Mitsuba's LLVM back end)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm15; \
	  else \
	    echo "Mitsuba needs libLLVM: on Debian, apt-get install -y libllvm15 (or set"; \
	    echo "DRJIT_LIBLLVM_PATH to a libLLVM.so); make bench-peer stops here"; exit 1; \
	  fi; }

# docs/BENCHMARKS.md and docs/benchmarks.png, every figure measured by this run; docs/FARM.md.
bench: $(STAMP) $(BENCH_VENV)/.installed libllvm
	$(PY) tools/bench.py --out docs
	$(PY) tools/bench_farm.py --out docs
	$(PY) tools/bench_scatter.py --out docs
	$(MAKE) bench-peer

# docs/PEER.md and docs/bench/peer.json: the frame pass beside Mitsuba 3 (analytic shapes,
# float32), timed on the same rays, its disagreements judged by the 60-digit reference;
# docs/SCATTER_PEER.md: the same on frames of 10^3 to 10^5 spheres.
bench-peer: $(STAMP) $(BENCH_VENV)/.installed libllvm
	$(PY) tools/bench_peer.py --out docs
	$(PY) tools/bench_peer_scatter.py --out docs

# docs/SCATTER.md alone: validate on Geometry Nodes scatters of 10^3 to 10^5 instances.
bench-scatter: $(STAMP)
	$(PY) tools/bench_scatter.py --out docs

# docs/FARM.md alone: 40 files through --jobs 2, the Flamenco job type's commands and --dask.
bench-farm: $(STAMP)
	$(PY) tools/bench_farm.py --out docs

# docs/ACCURACY.md, every figure measured by this run.
accuracy: $(STAMP)
	$(PY) tools/accuracy.py docs/ACCURACY.md

# The README's picture of the HTML report: a small batch, the page in headless Chromium
# (Debian's chromium package).
html-shot: $(STAMP)
	$(PY) tools/html_shot.py docs/html_report.png

# The README's pictures (the demo's snapshot, the HTML report), docs/ACCURACY.md and the
# generated parts of the reference pages (tools/docs.py: the options from the parser, the
# kinds' JSON fields, the module list; tests/test_docs.py fails when they are stale), made
# by this commit's code.
docs: demo accuracy html-shot
	cp out/snapshot.png docs/snapshot.png
	$(PY) tools/docs.py

extension: $(STAMP)
	mkdir -p dist
	$(BLENDER_EXT) build --source-dir . --output-dir dist
	$(BLENDER_EXT) validate dist/analytic_raycast-$$(sed -n 's/^version = "\(.*\)"/\1/p' blender_manifest.toml).zip

# The suite on bpy 4.2 LTS, 4.5 LTS, 5.0 (.venv) and the newest 5.x (Python 3.13).
test-all: test
	bash tools/test_matrix.sh

clean:
	rm -rf $(VENV) $(BENCH_VENV) .venv-bpy* out dist .pytest_cache
