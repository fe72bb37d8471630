# tools/report/report.mk -- `make report` (included by the Makefile): the
# speed of TRC and SRC against their error, measured from scratch, written to
# docs/report.md with its plots in docs/report/ (tools/report/report.py).
#
# The report runs in its own venv, build/report-venv: the test venv's
# packages (tools/setup-venv.sh: cffi, numpy, the segcast bindings linked
# with this tree's library) plus matplotlib and mpmath from PyPI.  The
# step-1/16 references are cached in build/report-cache only within one run:
# it is deleted before and after.  About 10-15 minutes on 2 cores;
# REPORT_ARGS=--quick gives the same report on tiny images in about a minute
# (for trying changes out; its numbers mean little).

REPORT_VENV ?= $(B)/report-venv
REPORT_ARGS ?=

report: $(B)/.deps-ok
	$(MAKE) all
	$(MAKE) venv VENV=$(REPORT_VENV)
	$(REPORT_VENV)/bin/python -c 'import matplotlib, mpmath' 2>/dev/null || \
	  $(REPORT_VENV)/bin/python -m pip install -q --disable-pip-version-check \
	    "matplotlib>=3.5" "mpmath>=1.2"
	rm -rf $(B)/report-cache
	$(REPORT_VENV)/bin/python tools/report/report.py --out docs/report.md \
	  --cache $(B)/report-cache $(REPORT_ARGS)
