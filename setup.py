"""The compiled core of svgkit (svgkit/_core.c); everything else is in pyproject.toml.

The extension is optional: without a C compiler the install still succeeds and svgkit
runs its pure-Python reference (see svgkit/accel.py).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "svgkit._core",
    ["svgkit/_core.c"],
    # No fused multiply-add: the core's arithmetic stays term by term the reference's.
    extra_compile_args=["-O2", "-ffp-contract=off"],
    optional=True,
)])
