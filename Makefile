# The compendium's commands. Every target builds .venv from environment.txt when it is missing.
PY        := .venv/bin/python
KERNEL    := banana-dem
KERNELSPEC := .venv/share/jupyter/kernels/$(KERNEL)/kernel.json
FIDELITY  ?= standard
SCHEDULER ?=
SEEDS     ?=
FIGURES_DIR ?=
LAB_ARGS  ?=
# Jupyter refuses to start as root unless told; a container's user often is root
ROOT_ARG  := $(if $(filter 0,$(shell id -u)),--allow-root)
export PYTHONHASHSEED := 0

.PHONY: setup test bench profile reproduce crosscode timings status lab clean

setup: .venv/.ready $(KERNELSPEC)

.venv/.ready: environment.txt
	python3 -m venv .venv
	.venv/bin/pip install --quiet --upgrade pip
	.venv/bin/pip install --quiet -r environment.txt
	$(PY) -c "import site, pathlib; pathlib.Path(site.getsitepackages()[0], 'banana_dem.pth').write_text('$(CURDIR)\n')"
	touch $@

# the notebooks' kernel (dem.faces.kernel), rewritten when its launcher changes
$(KERNELSPEC): .venv/.ready dem/faces/kernel.py
	$(PY) -m dem.faces.kernel install >/dev/null
	touch $@

# in parallel, one worker per core; a module's tests stay on one worker (its fixtures run once)
test: setup
	$(PY) -m pytest -q -n auto --dist loadscope tests

bench: setup
	$(PY) -m dem.faces.bench

profile: setup
	$(PY) -m dem.faces.bench.profile

reproduce: setup
	$(PY) -m dem.faces.reproduce --fidelity $(FIDELITY) $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(if $(SEEDS),--seeds $(SEEDS)) $(if $(FIGURES_DIR),--figures-dir $(FIGURES_DIR))

# the cross-code campaign (this engine and LIGGGHTS on the sweeps), resumable run by run; not
# part of reproduce, which only reads the runs it has shipped
crosscode: setup
	$(PY) -m dem.faces.crosscode

timings: setup
	$(PY) -m dem.faces.timings

# the run files under data/runs/: shipped (tracked by git) or computed here (not shipped)
status: setup
	@$(PY) -m dem.faces.status

# the project's root served (README, figures/, data/ browsable), its notebooks/ opened; a
# notebook of notebooks/ saved there is written without its outputs (dem.faces.lab), as git tracks it
lab: setup
	.venv/bin/jupyter lab --ServerApp.root_dir=$(CURDIR) --LabApp.default_url=/lab/tree/notebooks \
		--ContentsManager.pre_save_hook=dem.faces.lab.strip $(ROOT_ARG) $(LAB_ARGS)

clean:
	rm -rf build .pytest_cache
