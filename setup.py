"""Build of the compiled RK4 kernel (src/coopgvf/_rk4.c); the rest is in pyproject.toml.

The kernel is built with OpenMP (threads over agents) when the compiler supports it, without
otherwise, and the install goes on without it when no C compiler is found: coopgvf then runs
every case on its numpy engine (``coopgvf.kernels.available()`` says which).
"""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# -ffp-contract=off: no fused multiply-adds, so the kernel rounds like the numpy engine
BASE = ["-O3", "-ffp-contract=off"]
OPENMP = ["-fopenmp"]


class BuildKernel(build_ext):
    """Compile with OpenMP, retry without it, and never fail the install."""

    def build_extension(self, ext):
        for flags in (OPENMP, []):
            ext.extra_compile_args = BASE + flags
            ext.extra_link_args = list(flags)
            try:
                super().build_extension(ext)
                return
            except Exception as err:  # a compiler error is distutils' CompileError/LinkError
                note = "without OpenMP" if flags else "the numpy engine will be used"
                print(f"coopgvf: building the compiled kernel failed ({err}); {note}")


setup(
    ext_modules=[Extension("coopgvf._rk4", ["src/coopgvf/_rk4.c"], optional=True)],
    cmdclass={"build_ext": BuildKernel},
)
