# tests/fuzz/fuzz.mk -- libFuzzer targets for the command-line tool's readers
# (included by the Makefile).
#
#   make fuzz-build     build build/fuzz/fuzz_{nrrd,nifti,tf} with clang,
#                       -fsanitize=fuzzer,address,undefined
#   make fuzz           run each target for FUZZ_SECONDS (default 60) from
#                       its seeds in tests/fuzz/corpus/TARGET/; new inputs go
#                       to build/fuzz/corpus-TARGET/, crashes to build/fuzz/
#
# The readers parse memory buffers and never call the library, so a target
# links only the reader sources, zlib and libbz2.

FUZZ_SECONDS ?= 60
FUZZ_CC      ?= clang
FUZZ_CFLAGS  := -std=c99 -g -O1 -fno-omit-frame-pointer \
                -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
                -D_POSIX_C_SOURCE=200809L -Iinclude -Itools/segcast
FUZZ_READERS := tools/segcast/nrrd.c tools/segcast/nifti.c tools/segcast/raw.c \
                tools/segcast/convert.c tools/segcast/gz.c tools/segcast/bz2.c \
                tools/segcast/orient.c tools/segcast/tffile.c \
                tools/segcast/colorspace.c
FUZZ_TARGETS := nrrd nifti tf

.PHONY: fuzz-build
fuzz-build: $(FUZZ_TARGETS:%=$(B)/fuzz/fuzz_%)

$(B)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz_fetch.h $(FUZZ_READERS) tools/segcast/reader.h include/segcast.h
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $< $(FUZZ_READERS) -o $@ -lz -lbz2 -lm

fuzz: fuzz-build
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(B)/fuzz/corpus-$$t; \
	  echo "fuzz_$$t: $(FUZZ_SECONDS) s"; \
	  $(B)/fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=2048 $(FUZZ_FLAGS) \
	    -max_len=4096 -artifact_prefix=$(B)/fuzz/$$t- -print_final_stats=1 \
	    $(B)/fuzz/corpus-$$t tests/fuzz/corpus/$$t || exit 1; \
	done
