# tests/abi/abi.mk -- the ABI gate (included by the Makefile).
#
#   make check-abi     build/libsegcast.so.0 against every released baseline
#                      in tests/abi (tests/abi/abi_gate.py: abidiff, then the
#                      layouts of segcast_settings and segcast_stats); part of
#                      make check.  tests/cli/test_abi_gate.py shows that it
#                      fails on broken copies of the library, and runs a
#                      program built with the 0.1 header against this one.
#   make abi-baseline  at a release only: writes tests/abi/libsegcast-M.m.abi
#                      and tests/abi/segcast-M.m.h from this build, the
#                      baseline every later build is held to.

ABI_RELEASE := $(shell echo $(VERSION) | cut -d. -f1,2)

.PHONY: check-abi abi-baseline
check-abi: $(B)/.deps-ok $(B)/libsegcast.so.$(SOMAJOR)
	$(PYTHON) tests/abi/abi_gate.py $(B)/libsegcast.so.$(SOMAJOR) include

abi-baseline: $(B)/libsegcast.so.$(SOMAJOR)
	abidw --headers-dir include --drop-private-types --no-corpus-path --short-locs \
	  --no-comp-dir-path --out-file tests/abi/libsegcast-$(ABI_RELEASE).abi $<
	cp include/segcast.h tests/abi/segcast-$(ABI_RELEASE).h
