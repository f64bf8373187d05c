"""Only the optional compiled kernel; everything else is in pyproject.toml.

reference_shading/_gbuffer_kernel.c reads the compact G-buffer's hits in one pass (loaded with ctypes
by reference_shading/kernel.py). optional=True: where no C compiler is found the install goes on,
and Visibility reads hits in numpy with the same results.
"""
from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "reference_shading._gbuffer_kernel",
    sources=["reference_shading/_gbuffer_kernel.c"],
    extra_compile_args=["-O3", "-ffp-contract=off"],   # the arithmetic as written: fused only where fmaf says so
    libraries=["m"],
    optional=True,
)])
