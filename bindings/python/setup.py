"""Builds the segcast bindings: the cffi extension segcast._segcast, compiled
against include/segcast.h and linked with build/libsegcast.a of this tree
(see segcast_build.py).  The version is the header's SEGCAST_VERSION_STRING,
which is also what segcast_version() returns."""
import os
import re
import sys

from setuptools import setup

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import segcast_build  # noqa: E402  (the cffi builder: finds the tree)

with open(segcast_build.HEADER) as f:
    VERSION = re.search(r'#define SEGCAST_VERSION_STRING "([^"]+)"', f.read()).group(1)

segcast_build.write_build_info(os.path.join(os.path.dirname(os.path.abspath(__file__)), "segcast"))

setup(
    version=VERSION,
    cffi_modules=["segcast_build.py:ffibuilder"],
)
