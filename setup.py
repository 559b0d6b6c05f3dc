"""Builds the native library into the package for `pip install .`.

The library is a plain C shared object loaded with ctypes (it has no Python module init); it is
built as a setuptools extension only so that pip compiles it for the target machine. In the
checkout, `make` builds build/libspanfx.so instead and sets SPANFX_SKIP_NATIVE.
"""
import os
from glob import glob

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class build_plain_ext(build_ext):
    """Names the output libspanfx.so and exports no Python init symbol."""

    def get_ext_filename(self, ext_name):
        return os.path.join(*ext_name.split(".")) + ".so"

    def get_export_symbols(self, ext):
        return []


ext_modules = []
if not os.environ.get("SPANFX_SKIP_NATIVE"):
    ext_modules.append(
        Extension(
            "pyharness.libspanfx",
            sources=sorted(glob("rtl_model/*.c")) + sorted(glob("csrc/*.c")),
            extra_compile_args=["-std=c11", "-O3", "-falign-loops=32"],
            libraries=["m"],
            extra_link_args=["-pthread"],
        )
    )

setup(ext_modules=ext_modules, cmdclass={"build_ext": build_plain_ext})
