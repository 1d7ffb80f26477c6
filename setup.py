"""Build of the compiled core (src/coopgvf/model/_core.h, _core.c, _rk4.c); the rest: pyproject.toml.

One shared library, coopgvf.model._core: the per-agent mathematics (_core.h) and its two users, the
RK4 over agents (_rk4.c) and the on-board command of one agent (_core.c). It is built with
OpenMP (threads over agents) when the compiler supports it, without otherwise, and the install
goes on without it when no C compiler is found: coopgvf then runs every case on its numpy
engine and the controller on its numpy code (``coopgvf.model.compiled.available()`` says which)."""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# -ffp-contract=off: no fused multiply-adds, so the core rounds like the numpy engine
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
                note = "without OpenMP" if flags else "the numpy code will be used"
                print(f"coopgvf: building the compiled core failed ({err}); {note}")


setup(
    ext_modules=[
        Extension("coopgvf.model._core", ["src/coopgvf/model/_core.c", "src/coopgvf/model/_rk4.c"],
                  depends=["src/coopgvf/model/_core.h", "src/coopgvf/model/_avoid.h"], optional=True)
    ],
    cmdclass={"build_ext": BuildKernel},
)
