# imulog top level.
#
#   make          build the daemon, the simulator and the host tool (.venv/bin/imulog)
#   make test     C unit tests (ASan/UBSan + valgrind), ruff, Python tests, end-to-end tests,
#                 then the acceptance suite (make acceptance)
#   make acceptance  the end-to-end acceptance suite alone (tests/acceptance: one test per
#                 scenario); JUnit XML in out/acceptance.xml, each run's files in
#                 out/acceptance/run (docs/acceptance-suite.md)
#   make demo     record, analyse, show (scripts/demo): from real chips on /dev/i2c-1 if they
#                 answer (10 min at 200 Hz), else 30 virtual minutes of simulated 800 Hz data
#                 (imusim --virtual-time); then info, jitter and allan (+ plot)
#   make bench    benchmarks; results (with the command) written to docs/bench.md, figures to
#                 docs/figures (the speed-accuracy chart: bench/bench_speedacc.py, ≈ 6 min)
#   make bench-quick  every benchmark at a small size into out/quick (a smoke check)
#   make install  imulogd to $(PREFIX)/bin (/usr/local), the data directory $(DATADIR)
#                 (/var/lib/imulog), the systemd unit to $(PREFIX)/lib/systemd/system, the example
#                 config to $(SYSCONFDIR)/imulog (/etc; an existing imulogd.conf is kept);
#                 DESTDIR for staging. CROSS_COMPILE=aarch64-linux-gnu- installs the cross build
#   make fuzz     FUZZ_N (default 50000) seeded mutant recordings through the CLI (FUZZ_ALL=1:
#                 every command on every mutant)
#   make clean
#
# Python: a virtual environment in .venv with host/ installed in editable mode (extras dev, plot,
# bench). PYTHON picks the interpreter that creates it (Python >= 3.11).

PYTHON ?= python3
VENV   := .venv
FW     := firmware/build
OUT    := out

# make demo: scripts/demo holds the defaults; DEMO_* variables given to make (command line or
# environment) reach it through the environment.

# make install: the daemon to $(PREFIX)/bin and the data directory the README's hardware example
# records into, both under $(DESTDIR) (for packaging).
PREFIX     ?= /usr/local
DATADIR    ?= /var/lib/imulog
SYSCONFDIR ?= /etc
UNITDIR    ?= $(PREFIX)/lib/systemd/system
CROSS_COMPILE ?=
ifneq ($(CROSS_COMPILE),)
DAEMON := firmware/build-$(firstword $(subst -, ,$(CROSS_COMPILE)))/imulogd
else
DAEMON := $(FW)/imulogd
endif

.PHONY: all firmware venv test acceptance demo bench bench-quick clean install
all: firmware venv

firmware:
	$(MAKE) -C firmware

venv: $(VENV)/.installed

# The compiled ADEV kernel (host/imulog/_adev.c) is built by pip through host/setup.py: a change
# of either reinstalls.
$(VENV)/.installed: host/pyproject.toml host/setup.py host/imulog/_adev.c
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e 'host[dev,plot,bench]'
	touch $@

test: all
	$(MAKE) -C firmware check
	$(VENV)/bin/ruff check host tests bench
	$(VENV)/bin/python -m pytest -q host/tests tests --ignore=tests/acceptance
	$(MAKE) acceptance

# The acceptance suite alone: the JUnit XML for CI, and the files of every scenario's run kept
# (pytest's --basetemp, emptied at the start) so that a failure's files can be looked at.
acceptance: all
	@mkdir -p $(OUT)/acceptance
	$(VENV)/bin/python -m pytest -q tests/acceptance --junitxml=$(OUT)/acceptance.xml \
	    -o junit_suite_name=acceptance --basetemp=$(OUT)/acceptance/run

demo: all
	FW=$(FW) VENV=$(VENV) OUT=$(OUT) ./scripts/demo

STAGE = $(VENV)/bin/python bench/stages.py run $(OUT)/bench-stages.jsonl

bench: all
	@mkdir -p $(OUT)
	@rm -f $(OUT)/bench-stages.jsonl
	$(VENV)/bin/pip install -q -e 'host[benchmark]'
	$(STAGE) adev -- $(VENV)/bin/python bench/bench_adev.py --out $(OUT)/bench-adev.md
	$(STAGE) analyze -- $(VENV)/bin/python bench/bench_analyze.py --out $(OUT)/bench-analyze.md
	$(STAGE) acq -- $(VENV)/bin/python bench/bench_acq.py --out $(OUT)/bench-acq.md --figure docs/figures/acq-speedacc.png
	$(STAGE) speedacc -- $(VENV)/bin/python bench/bench_speedacc.py --out $(OUT)/bench-speedacc.md --figures docs/figures
	$(STAGE) regime-figures -- $(VENV)/bin/python bench/regime_figures.py --out docs/figures
	$(VENV)/bin/python bench/stages.py report $(OUT)/bench-stages.jsonl --out $(OUT)/bench-stages.md
	{ echo "# Benchmarks"; echo; echo "Written by \`make bench\`; each section names the command that produced it."; \
	  echo; cat $(OUT)/bench-analyze.md; echo; cat $(OUT)/bench-adev.md; echo; cat $(OUT)/bench-acq.md; \
	  echo; cat $(OUT)/bench-speedacc.md; echo; cat $(OUT)/bench-stages.md; } > docs/bench.md
	@echo "results: docs/bench.md"

# Every benchmark at a small size (a smoke check: they run and write their outputs), into
# $(OUT)/quick; docs/ is not touched. Minutes, not a measurement.
QSTAGE = $(VENV)/bin/python bench/stages.py run $(OUT)/quick/bench-stages.jsonl

bench-quick: all
	@mkdir -p $(OUT)/quick
	@rm -f $(OUT)/quick/bench-stages.jsonl
	$(VENV)/bin/pip install -q -e 'host[benchmark]'
	$(QSTAGE) adev -- $(VENV)/bin/python bench/bench_adev.py --hours 0.05 --axes 2 --repeat 1 --out $(OUT)/quick/bench-adev.md
	$(QSTAGE) analyze -- $(VENV)/bin/python bench/bench_analyze.py --hours 0.05 --repeat 1 --work $(OUT)/quick/work --out $(OUT)/quick/bench-analyze.md
	$(QSTAGE) acq -- $(VENV)/bin/python bench/bench_acq.py --duration 4 --baseline 1 --repeat 1 --rates 200 --jobs 2 --out $(OUT)/quick/bench-acq.md --figure $(OUT)/quick/acq-speedacc.png
	$(QSTAGE) speedacc -- $(VENV)/bin/python bench/bench_speedacc.py --quick --out $(OUT)/quick/bench-speedacc.md --figures $(OUT)/quick
	$(QSTAGE) regime-figures -- $(VENV)/bin/python bench/regime_figures.py --out $(OUT)/quick
	$(VENV)/bin/python bench/stages.py report $(OUT)/quick/bench-stages.jsonl --out $(OUT)/quick/bench-stages.md
	@echo "quick results: $(OUT)/quick"

# The unit names $(PREFIX)/bin/imulogd and the config file under $(SYSCONFDIR); imulogd.conf is
# installed only if absent (an edited one survives a reinstall); the example is always refreshed.
install:
	$(MAKE) -C firmware CROSS_COMPILE=$(CROSS_COMPILE)
	install -d $(DESTDIR)$(PREFIX)/bin
	install -m 0755 $(DAEMON) $(DESTDIR)$(PREFIX)/bin/imulogd
	install -d -m 0750 $(DESTDIR)$(DATADIR)
	install -d $(DESTDIR)$(UNITDIR)
	sed -e 's|/usr/local/bin/imulogd|$(PREFIX)/bin/imulogd|' \
	    -e 's|/etc/imulog/|$(SYSCONFDIR)/imulog/|' -e 's|/var/lib/imulog|$(DATADIR)|' \
	    firmware/imulogd.service > $(DESTDIR)$(UNITDIR)/imulogd.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/imulogd.service
	install -d $(DESTDIR)$(SYSCONFDIR)/imulog
	install -m 0644 firmware/imulogd.conf.example $(DESTDIR)$(SYSCONFDIR)/imulog/imulogd.conf.example
	test -e $(DESTDIR)$(SYSCONFDIR)/imulog/imulogd.conf || \
	    install -m 0644 firmware/imulogd.conf.example $(DESTDIR)$(SYSCONFDIR)/imulog/imulogd.conf

clean:
	$(MAKE) -C firmware clean
	rm -rf $(OUT)

FUZZ_N ?= 50000
.PHONY: fuzz
fuzz: venv
	FUZZ_N=$(FUZZ_N) $(VENV)/bin/python -m pytest -q -p no:cacheprovider \
	    host/tests/test_fuzz.py -k mutants
