"""The build: the package (configured in pyproject.toml) and its entry kernels compiled ahead of
time into `ft_ompl.kernels._compiled` (see ft_ompl/kernels/ahead_of_time.py), so that a first run
does not spend its seconds compiling them. Without a C compiler, or with FT_OMPL_AOT=0, the
package installs without that module and compiles the kernels on first use instead."""

import os
import sys
import tempfile

from setuptools import setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))


class BuildKernels(build_ext):
    """setuptools' build_ext, plus numba.pycc's step that compiles the Python kernels to object
    files first; a failure there leaves the module out instead of failing the install."""

    def build_extension(self, ext):
        try:
            ext._prepare_object_files(self)
            super().build_extension(ext)
        except Exception as exc:  # noqa: BLE001 - any failure: the kernels compile on first use
            print(f"ft_ompl: kernels not compiled ahead of time ({type(exc).__name__}: {exc}); "
                  "they compile on first use instead", file=sys.stderr)


def extensions():
    if os.environ.get("FT_OMPL_AOT", "1") == "0":
        return []
    sys.path.insert(0, HERE)
    # numba's cache of what the build compiles on the way: a throw-away folder, not the user's.
    os.environ.setdefault("NUMBA_CACHE_DIR", tempfile.mkdtemp(prefix="ft_ompl_build_"))
    try:
        from ft_ompl.kernels.ahead_of_time import extension
        return [extension()]
    except Exception as exc:  # noqa: BLE001 - e.g. a numba without pycc
        print(f"ft_ompl: kernels not compiled ahead of time ({type(exc).__name__}: {exc})", file=sys.stderr)
        return []


setup(ext_modules=extensions(), cmdclass={"build_ext": BuildKernels})
