"""The compiled core of svgkit (svgkit/_core.c, svgkit/_ingest.c, svgkit/_csv.c, svgkit/_spatial.c, svgkit/_tracks.c); everything else is in pyproject.toml.

The extension is optional: without a C compiler the install still succeeds and svgkit
runs its pure-Python reference (see svgkit/accel.py).
"""

import sys

from setuptools import Extension, setup

# No fused multiply-add: the core's arithmetic stays term by term the reference's.
FLAGS = ["/O2", "/fp:precise"] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]

setup(ext_modules=[Extension(
    "svgkit._core",
    ["svgkit/_core.c", "svgkit/_ingest.c", "svgkit/_csv.c", "svgkit/_spatial.c", "svgkit/_tracks.c"],
    depends=["svgkit/_core.h"],
    extra_compile_args=FLAGS,
    optional=True,
)])
