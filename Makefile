# imulog top level.
#
#   make          build the daemon, the simulator and the host tool (.venv/bin/imulog)
#   make test     C unit tests (ASan/UBSan + valgrind), ruff, Python tests, end-to-end tests
#   make demo     record 30 virtual minutes of simulated 800 Hz data (imusim --virtual-time),
#                 then info, jitter and allan (+ plot)
#   make clean
#
# Python: a virtual environment in .venv with host/ installed in editable mode (extras dev, plot,
# bench). PYTHON picks the interpreter that creates it (Python >= 3.11).

PYTHON ?= python3
VENV   := .venv
FW     := firmware/build
OUT    := out

DEMO_RATE     ?= 800
DEMO_DURATION ?= 1800
DEMO_SCENARIO ?= firmware/sim/scenarios/bench-static.ini

.PHONY: all firmware venv test demo clean
all: firmware venv

firmware:
	$(MAKE) -C firmware

venv: $(VENV)/.installed

$(VENV)/.installed: host/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e 'host[dev,plot,bench]'
	touch $@

test: all
	$(MAKE) -C firmware check
	$(VENV)/bin/ruff check host tests
	$(VENV)/bin/python -m pytest -q host/tests tests

demo: all
	@mkdir -p $(OUT)
	@rm -f $(OUT)/demo.imlog $(OUT)/demo-allan.png
	@echo "== recording $(DEMO_DURATION) virtual s at $(DEMO_RATE) Hz on the simulated chips ($(DEMO_SCENARIO))"
	$(FW)/imusim --virtual-time --scenario $(DEMO_SCENARIO) -- $(FW)/imulogd --rate $(DEMO_RATE) --duration $(DEMO_DURATION) --out $(OUT)/demo.imlog
	@echo "== imulog info"
	$(VENV)/bin/imulog info $(OUT)/demo.imlog
	@echo "== imulog jitter"
	$(VENV)/bin/imulog jitter $(OUT)/demo.imlog
	@echo "== imulog allan"
	$(VENV)/bin/imulog allan $(OUT)/demo.imlog --plot $(OUT)/demo-allan.png
	@echo "recording: $(OUT)/demo.imlog"
	@echo "Allan deviation plot: $(OUT)/demo-allan.png"

clean:
	$(MAKE) -C firmware clean
	rm -rf $(OUT)
