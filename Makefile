# heliovision: every target installs what it needs into .venv first.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
SIM    ?= all
WAVES  ?= 0
BENCH  ?=
JOBS   ?= 2
CORES  ?=

# make pnr's options (tb/pnr.py reads them from the environment), and make bench's FOOTAGE
export PNR_SEEDS PNR_ALLOW_FAIL PNR_FORCE FOOTAGE
# Amaranth orders a module's clock-domain ports by Python's string hashing: a fixed seed gives the same
# Verilog in every run, which make pnr's reuse of results (keyed by the Verilog) needs.
synth pnr bench verilog ise: export PYTHONHASHSEED := 0

export HV_SIM := $(SIM)
export HV_WAVES := $(WAVES)

.PHONY: venv test sim verilog lint bench synth pnr clean demo ise

$(VENV)/.installed: pyproject.toml
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test]'
	touch $@

venv: $(VENV)/.installed

$(VENV)/.synth: $(VENV)/.installed
	$(VPY) -m pip install -q -e '.[test,synth]'
	touch $@

$(VENV)/.pnr: $(VENV)/.synth
	$(VPY) -m pip install -q -e '.[test,synth,pnr]'
	touch $@

## make test: the whole suite (golden models, software, cocotb on SIM=all|icarus|verilator),
## except the runs of minutes each (pytest marker `long`: full frames and the whole sensor under Icarus,
## the per-pixel cocotb VGA frames), which make sim runs
test: venv
	$(VPY) -m pytest -n $(JOBS) -m "not long" --durations=15 tb

## make sim: every cocotb simulation, full frames on both simulators; WAVES=1 writes FST waveforms
sim: venv
	$(VPY) -m pytest -n $(JOBS) -m sim tb

## make demo: the paper's drift and target experiments, rendered and run (build/demo/report.md, fig5.png, fig6.png)
demo: venv
	$(VENV)/bin/heliovision demo --out build/demo

## make verilog: build/verilog/<core>.v for every core
verilog: venv
	$(VENV)/bin/heliovision verilog --out build/verilog

## make ise [PINS=constraints/helios_pins.toml]: the ISE build tree of the sensor on an XC4VFX60 board
## (build/ise/: Verilog, project, UCF with the clock periods, build scripts); ISE itself is not needed
PINS ?= constraints/helios_pins.toml
ise: venv
	$(VENV)/bin/heliovision ise --pins $(PINS) --out build/ise

## make lint: verilator --lint-only -Wall on every generated module, ruff on the Python
lint: verilog
	$(VPY) -m tb.lint build/verilog
	$(VENV)/bin/ruff check hdl sw tb

## make bench [BENCH=group] [FOOTAGE=video]: measured figures, also in build/bench/results.json
bench: $(VENV)/.pnr
	$(VPY) -m tb.bench $(BENCH)

## make synth [CORES="a b"]: Yosys synth_xilinx -family xc4v cell counts per core and the sensor against
## the XC4VFX60 (build/synth/); a core Yosys fails on fails the target with the end of its log
synth: $(VENV)/.synth
	$(VPY) -m tb.synth $(CORES)

## make pnr [CORES="a b"] [PNR_SEEDS="1 2 3"] [PNR_ALLOW_FAIL=1] [PNR_FORCE=1]: Yosys synth_ecp5 and
## nextpnr-ecp5 at 100 MHz (constraints/heliovision.sdc): fmax, cells, worst path (build/pnr/results.json);
## fails when a core misses 100 MHz
pnr: $(VENV)/.pnr
	$(VPY) -m tb.pnr $(CORES)

clean:
	rm -rf build
