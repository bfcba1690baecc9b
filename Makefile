# pendulumd: build, test, bench, lint.
#
#   make          build bin/pendulumd (installs missing Debian packages first)
#   make run      build and start the daemon on ./var/pendulumd.db
#   make test     build and run every test: unit (plain, ASan+UBSan, valgrind), then
#                 every tests/*/run.sh suite (CLI, references, daemon)
#   make bench    benchmarks against GSL and SciPy (and later PyTorch), printed as ratios
#   make lint     cppcheck + clang-tidy + clang-format check
#
# Dependencies are resolved by tools/deps.sh, then the real work happens in a
# sub-make so that pkg-config runs only once the packages are there.

.DEFAULT_GOAL := all

BUILD     ?= build
SAN       ?= 0
CC        ?= cc
PYTHON    ?= /usr/bin/python3

DEPS_BUILD = pkg-config libmicrohttpd-dev libjansson-dev libopenblas-dev libsqlite3-dev \
             libcurl4-openssl-dev
DEPS_TEST  = python3-scipy python3-numpy python3-torch valgrind
DEPS_BENCH = libgsl-dev python3-scipy python3-numpy python3-torch wrk

PKGS      = jansson libmicrohttpd sqlite3 libcurl openblas
PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS))
PKG_LIBS   = $(shell pkg-config --libs $(PKGS))

WARN      = -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes
CFLAGS_BASE = -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -g $(WARN)
ifeq ($(SAN),1)
  OPT     = -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
  LDSAN   = -fsanitize=address,undefined
else
  OPT     = -O2
  LDSAN   =
endif
CORE_CFLAGS   = $(CFLAGS_BASE) $(OPT) -Icore $(shell pkg-config --cflags openblas)
SERVER_CFLAGS = $(CFLAGS_BASE) $(OPT) -Icore -Iserver $(PKG_CFLAGS)
LDLIBS        = $(PKG_LIBS) -lpthread -lm

CORE_SRC   = $(wildcard core/*.c)
SERVER_SRC = $(filter-out server/main.c,$(wildcard server/*.c))
UNIT_SRC   = $(wildcard tests/unit/*.c)
# Files compiled into the binary (server/embed.h): NAME=PATH or PATH.
EMBED_FILES = $(sort $(wildcard migrations/*.sql)) $(wildcard server/openapi.json) \
              $(sort $(wildcard client/dashboard/*.html client/dashboard/*.js client/dashboard/*.css)) \
              $(DASHBOARD_EMBED)
EMBED_PATHS = $(foreach f,$(EMBED_FILES),$(lastword $(subst =, ,$(f))))

# >>> dashboard: the dashboard's build steps (owned by the dashboard's author)
# uPlot comes from npm (client/dashboard/package-lock.json, `npm ci`); its
# dist files are copied to $(BUILD)/dashboard and embedded flat under
# client/dashboard/, served by the daemon at /dashboard/NAME
# (server/api_dashboard.c), with the standard cases for the form.
DASH_DIR   = client/dashboard
DASH_OUT   = $(BUILD)/dashboard
DASH_NPM   = $(DASH_DIR)/node_modules/.package-lock.json
DASH_VENDOR = uPlot.iife.min.js uPlot.min.css
DASHBOARD_EMBED = $(foreach f,$(DASH_VENDOR),$(DASH_DIR)/$(f)=$(DASH_OUT)/$(f)) \
                  $(DASH_DIR)/cases.json=data/cases.json
dashboard: $(DASH_VENDOR:%=$(DASH_OUT)/%)
$(DASH_NPM): $(DASH_DIR)/package.json $(DASH_DIR)/package-lock.json
	@command -v npm >/dev/null 2>&1 || sh tools/deps.sh nodejs npm
	cd $(DASH_DIR) && npm ci --no-audit --no-fund --loglevel=error
	@touch $@
$(DASH_OUT)/%: $(DASH_NPM)
	@mkdir -p $(@D)
	cp $(DASH_DIR)/node_modules/uplot/dist/$* $@
# <<< dashboard

# >>> client: pendulumctl (C, libcurl + jansson)
CLIENT_SRC = $(wildcard client/*.c)
CLIENT_OBJ = $(CLIENT_SRC:%.c=$(BUILD)/%.o)
CTL_BIN    = $(if $(CLIENT_SRC),$(BUILD)/pendulumctl)
# <<< client
EMBED_OBJ  = $(BUILD)/gen/embedded.o
CORE_OBJ   = $(CORE_SRC:%.c=$(BUILD)/%.o)
SERVER_OBJ = $(SERVER_SRC:%.c=$(BUILD)/%.o) $(EMBED_OBJ)
UNIT_OBJ   = $(UNIT_SRC:%.c=$(BUILD)/%.o)

BIN        = $(BUILD)/pendulumd
UNIT_BIN   = $(BUILD)/unit_tests

.PHONY: all deps test-deps bench-deps build run test check unit suite dashboard \
        memcheck bench lint format clean

all: deps
	@$(MAKE) --no-print-directory dashboard
	@$(MAKE) --no-print-directory build
	@mkdir -p bin && ln -sf ../$(BIN) bin/pendulumd
	@if [ -n "$(CTL_BIN)" ]; then ln -sf ../$(CTL_BIN) bin/pendulumctl; fi

deps:
	@sh tools/deps.sh $(DEPS_BUILD)

test-deps: deps
	@sh tools/deps.sh $(DEPS_TEST)

bench-deps: deps
	@sh tools/deps.sh $(DEPS_BENCH)

build: $(BIN) $(UNIT_BIN) $(CTL_BIN)

run: all
	./bin/pendulumd serve

test: test-deps
	@$(MAKE) --no-print-directory dashboard
	@$(MAKE) --no-print-directory check

# Every suite runs even when an earlier one fails; the exit status is the OR.
check: build
	@status=0; \
	$(MAKE) --no-print-directory unit || status=1; \
	$(MAKE) --no-print-directory BUILD=build/san SAN=1 unit || status=1; \
	$(MAKE) --no-print-directory memcheck || status=1; \
	for suite in tests/*/run.sh; do \
	    echo "== $$suite"; sh $$suite $(BUILD) || status=1; \
	done; \
	if [ $$status -eq 0 ]; then echo "make test: all suites passed"; \
	else echo "make test: FAILED"; fi; exit $$status

unit: $(UNIT_BIN)
	@echo "== unit tests ($(BUILD))"
	@$(UNIT_BIN)

# valgrind runs a program on one core, so the tests are split into one shard
# per core (unit_tests --shard K/N), each its own valgrind and log.
MEMCHECK_SHARDS ?= $(shell nproc 2>/dev/null || echo 2)

# valgrind interprets a program on one core, so one valgrind per core share
# the tests through a claim folder (unit_tests --claim DIR), each its own log.
MEMCHECK_JOBS ?= $(shell nproc 2>/dev/null || echo 2)

memcheck: $(UNIT_BIN)
	@echo "== valgrind memcheck (unit tests, $(MEMCHECK_JOBS) processes)"
	@rm -rf $(BUILD)/memcheck.claim $(BUILD)/memcheck.*.log && mkdir -p $(BUILD)/memcheck.claim && \
	pids=""; k=0; while [ $$k -lt $(MEMCHECK_JOBS) ]; do \
	    valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect \
	        $(UNIT_BIN) --claim $(BUILD)/memcheck.claim > $(BUILD)/memcheck.$$k.log 2>&1 & \
	    pids="$$pids $$!"; k=$$((k + 1)); \
	done; \
	status=0; k=0; for p in $$pids; do \
	    if ! wait $$p; then status=1; cat $(BUILD)/memcheck.$$k.log; fi; \
	    k=$$((k + 1)); \
	done; \
	cat $(BUILD)/memcheck.*.log | awk '/^unit: /{p += $$2; f += $$4} \
	    END {printf "memcheck: %d passed, %d failed\n", p, f}'; \
	exit $$status

# One suite per folder: tests/NAME/run.sh BUILD_DIR (real binary, real files,
# real daemon where needed). `make suite S=cli` runs one.
suite: $(BIN) $(CTL_BIN)
	@sh tests/$(S)/run.sh $(BUILD)

bench: bench-deps
	@$(MAKE) --no-print-directory build
	@sh bench/run.sh $(BUILD)

lint: deps
	@sh tools/lint.sh

format:
	clang-format -i core/*.[ch] server/*.[ch] client/*.[ch] tests/unit/*.[ch]

clean:
	rm -rf build bin

$(BIN): $(BUILD)/server/main.o $(SERVER_OBJ) $(CORE_OBJ)
	$(CC) $(LDSAN) -o $@ $^ $(LDLIBS)

$(UNIT_BIN): $(UNIT_OBJ) $(SERVER_OBJ) $(CORE_OBJ)
	$(CC) $(LDSAN) -o $@ $^ $(LDLIBS)

$(BUILD)/pendulumctl: $(CLIENT_OBJ)
	$(CC) $(LDSAN) -o $@ $^ $(shell pkg-config --libs jansson libcurl) -lm

$(BUILD)/client/%.o: client/%.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_BASE) $(OPT) -Iclient $(shell pkg-config --cflags jansson libcurl) -MMD -MP -c -o $@ $<

$(BUILD)/core/%.o: core/%.c
	@mkdir -p $(@D)
	$(CC) $(CORE_CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/server/%.o: server/%.c
	@mkdir -p $(@D)
	$(CC) $(SERVER_CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/gen/embedded.c: $(EMBED_PATHS) tools/embed.sh Makefile
	@mkdir -p $(@D)
	sh tools/embed.sh $@ $(EMBED_FILES)

$(BUILD)/gen/embedded.o: $(BUILD)/gen/embedded.c
	$(CC) $(SERVER_CFLAGS) -Wno-missing-prototypes -c -o $@ $<

$(BUILD)/tests/unit/%.o: tests/unit/%.c
	@mkdir -p $(@D)
	$(CC) $(SERVER_CFLAGS) -Itests/unit -MMD -MP -c -o $@ $<

-include $(CORE_OBJ:.o=.d) $(SERVER_OBJ:.o=.d) $(UNIT_OBJ:.o=.d) $(CLIENT_OBJ:.o=.d) $(BUILD)/server/main.d
