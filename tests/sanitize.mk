# tests/sanitize.mk -- reliability checks (included by the Makefile).
#
#   make check-sanitize  every C test and the CLI tests on a separate build,
#                        build/asan: ASan + UBSan (nothing recovers: the first
#                        report fails the test), LeakSanitizer at exit, and
#                        the allocation fault-injection hook compiled in
#                        (-DSEGCAST_FAULT_INJECTION, test_fault_injection);
#                        then check-valgrind and check-tsan.  The Python
#                        binding tests stay out: they would load the ASan
#                        library into an uninstrumented interpreter.
#   make check-valgrind  one render per backend (CPU, OpenCL) of the plain
#                        build under valgrind: no error, no leak of ours.
#   make check-tsan      test_concurrency and test_determinism (8 contexts
#                        on one volume, 1..16 render threads) under
#                        ThreadSanitizer, build/tsan.
#   make check-fuzz      each fuzz target (tests/fuzz/fuzz_*.c) for 20 s
#                        from its committed corpus (make fuzz: a minute).
#   make golden          rewrites tests/golden/ from the current renderer
#                        (tests/golden/README.md); no test ever does that.
#
# Third-party code (the OpenCL ICD loader, PoCL and its LLVM) keeps memory
# for the life of the process; tests/lsan.supp and tests/valgrind.supp
# suppress reports in those libraries only, never in segcast.  One more
# step is needed for LeakSanitizer: libsegcast dlopens the ICD loader per
# context and dlcloses it with the context, and ocl-icd's platform list,
# held in its globals, then becomes unreachable with its code unmapped, so
# LSan reports it with "<unknown module>" frames that no suppression can
# name.  Preloading libOpenCL.so.1 keeps the loader resident, as in any
# program linked with it (verify_asan_link_order=0 lets it come before the
# ASan runtime, which still intercepts its allocations).

SAN_B     := build/asan
# GCC's -fsanitize=undefined leaves out float-cast-overflow: an out-of-range
# double -> integer conversion (a lattice index, a pixel) is undefined in C,
# so it is asked for by name.
SAN_FLAGS := -fsanitize=address,undefined,float-cast-overflow \
             -fno-sanitize-recover=all -fno-omit-frame-pointer
SAN_OPENCL := $(shell /sbin/ldconfig -p 2>/dev/null | grep -q 'libOpenCL\.so\.1 ' && echo libOpenCL.so.1)
# allocator_may_return_null: a huge allocation returns NULL (the library's
# OUT_OF_MEMORY path) instead of ASan stopping the program.
SAN_ENV   := ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1:detect_stack_use_after_return=1:strict_string_checks=1:verify_asan_link_order=0 \
             LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
             UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
             $(if $(SAN_OPENCL),LD_PRELOAD=$(SAN_OPENCL))

check-sanitize: $(B)/.deps-ok
	CFLAGS='$(SAN_FLAGS)' LDFLAGS='$(SAN_FLAGS)' CPPFLAGS='-DSEGCAST_FAULT_INJECTION' \
	  $(MAKE) B=$(SAN_B) OPT=-O1 lib cli tests bench-bin
	$(MAKE) $(VENV)/.ok
	$(SAN_ENV) B=$(SAN_B) PY=$(VENV)/bin/python PYDIRS=tests/cli \
	  SEGCAST_BIN=$(CURDIR)/$(SAN_B)/segcast sh tests/run.sh
	$(MAKE) check-valgrind
	$(MAKE) check-tsan

# PoCL makes this slow under valgrind (about 20 s with its kernel cache
# warm), so --once renders just once on each backend; errors and definite
# or indirect leaks fail it.
# --keep-debuginfo: the ICD loader's frames keep their names after it is
# unloaded, so tests/valgrind.supp can name it.
VALGRIND := valgrind -q --error-exitcode=99 --leak-check=full --keep-debuginfo=yes \
            --errors-for-leak-kinds=definite,indirect --show-leak-kinds=definite,indirect \
            --suppressions=$(CURDIR)/tests/valgrind.supp

# The plain run first fills PoCL's kernel cache (~/.cache/pocl): LLVM
# compiling the kernels under valgrind would take minutes.
check-valgrind: $(B)/.deps-ok
	$(MAKE) lib tests
	$(B)/tests/test_concurrency --once
	$(VALGRIND) $(B)/tests/test_concurrency --once

# --- fuzzing ------------------------------------------------------------------
#
# tests/fuzz/fuzz.mk builds and runs the readers' targets; fuzz_api needs the
# library itself, built here with clang for libFuzzer into its own tree, and
# joins FUZZ_TARGETS so that `make fuzz` runs it too.  check-fuzz is the
# short run of make check: FUZZ_SECONDS = 20 for each target.  Clang, unlike
# GCC, warns about unused static inline helpers in a .c file (lib/simd/), so
# that one warning is not an error in this build.

FUZZ_CC        ?= clang
FUZZ_LIB_B     := $(B)/fuzz/lib-api
FUZZ_API_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined \
                  -fno-omit-frame-pointer
FUZZ_TARGETS   += api

fuzz-build: $(B)/fuzz/fuzz_api

.PHONY: fuzz-api-lib
fuzz-api-lib:
	CFLAGS='$(FUZZ_API_FLAGS) -fsanitize=fuzzer-no-link -Wno-error=unused-function' \
	  LDFLAGS='$(FUZZ_API_FLAGS)' \
	  $(MAKE) CC=$(FUZZ_CC) B=$(FUZZ_LIB_B) OPT=-O1 $(FUZZ_LIB_B)/libsegcast.a

$(B)/fuzz/fuzz_api: tests/fuzz/fuzz_api.c fuzz-api-lib
	@mkdir -p $(@D)
	$(FUZZ_CC) -std=c99 -g -O1 $(FUZZ_API_FLAGS) -fsanitize=fuzzer -D_POSIX_C_SOURCE=200809L \
	  -Iinclude $< $(FUZZ_LIB_B)/libsegcast.a -o $@ -lm -lpthread -ldl

# Ends with a summary line (one count per target), the closing line that
# CI reads.  A fixed seed makes a CI run replay the same inputs (a slower
# machine runs a prefix of them), so CI does not pass or fail by chance;
# `make fuzz` keeps libFuzzer's random seed for exploration.
check-fuzz: $(B)/.deps-ok
	$(MAKE) fuzz FUZZ_SECONDS=20 FUZZ_FLAGS=-seed=1
	@echo "fuzz: $(words $(FUZZ_TARGETS)) passed, 0 failed"

TSAN_B := build/tsan

check-tsan: $(B)/.deps-ok
	CFLAGS='-fsanitize=thread' LDFLAGS='-fsanitize=thread' \
	  $(MAKE) B=$(TSAN_B) OPT=-O1 $(TSAN_B)/tests/test_determinism $(TSAN_B)/tests/test_concurrency
	TSAN_OPTIONS=halt_on_error=1 $(TSAN_B)/tests/test_determinism
	TSAN_OPTIONS=halt_on_error=1 $(TSAN_B)/tests/test_concurrency

golden: $(B)/.deps-ok
	$(MAKE) lib tests
	$(B)/tests/test_determinism --write-golden tests/golden

.PHONY: check-valgrind check-tsan check-fuzz golden
