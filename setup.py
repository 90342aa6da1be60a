"""Packaging hook: the wheel carries the page's front-end build, copied from node_modules (npm ci), and the
compact graph's builder compiled with mypyc where a C compiler is at hand (else it runs as plain Python)."""

import os
import runpy
import shutil
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist
from setuptools.errors import CCompilerError, ExecError, PlatformError

ROOT = Path(__file__).resolve().parent
# npm package -> the files of it the page loads, and its licences
VENDOR = {
    "vis-network": ["standalone/umd/vis-network.min.js", "LICENSE-MIT", "LICENSE-APACHE-2.0", "package.json"],
    # MIT, as its package.json says (the npm package carries no licence file)
    "@zazuko/yasgui": ["build/yasgui.min.js", "build/yasgui.min.css", "package.json"],
}


def _vendor_files():
    """(source in node_modules, path under the package's folder) for every file of VENDOR; all must be there."""
    for package, files in VENDOR.items():
        for name in files:
            source = ROOT / "node_modules" / package / name
            if not source.is_file():
                raise SystemExit(f"{source} is missing: run npm ci before building the wheel")
            yield source, Path(package) / name


def _copy(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source, target)


class BuildWithVendor(build_py):
    """build_py that also copies the served npm files into mixing_kb/web/vendor of the build."""

    def run(self):
        super().run()
        if self.editable_mode:
            return  # an editable install serves node_modules itself
        for source, name in _vendor_files():
            _copy(source, Path(self.build_lib) / "mixing_kb" / "web" / "vendor" / name)


class SdistWithVendor(sdist):
    """sdist that carries the same npm files in its node_modules, so a wheel built from it has them too."""

    def make_release_tree(self, base_dir, files):
        super().make_release_tree(base_dir, files)
        for source, name in _vendor_files():
            _copy(source, Path(base_dir) / "node_modules" / name)


# Compiled to C by mypyc: the same source, about a fifth quicker at building an upload's graph. The .py stays the
# source of truth; MIXING_KB_PURE_PYTHON=1 builds nothing.
# read from the file, not imported: the package's dependencies need not be installed to build it
COMPILED = [name.replace(".", "/") + ".py"
            for name in runpy.run_path(str(ROOT / "mixing_kb" / "core" / "compiled.py"))["COMPILED"]]
# what they import is not compiled and need not be analysed (a minute saved): it is typed Any to mypyc
MYPYC_FLAGS = ["--follow-imports=skip", "--ignore-missing-imports"]


class BuildOrStayPure(build_ext):
    """build_ext that has mypyc write the C of COMPILED (only when it builds, not for every setup.py call) and
    leaves the modules plain Python, with a warning, when mypyc or a C compiler is missing."""

    def finalize_options(self):
        if any(isinstance(ext, _Placeholder) for ext in self.distribution.ext_modules or ()):
            try:
                from mypyc.build import mypycify
            except ImportError:
                print("mypyc is not installed: the graph builder stays plain Python", file=sys.stderr)
                self.distribution.ext_modules = []
            else:
                try:
                    self.distribution.ext_modules = mypycify(
                        [*MYPYC_FLAGS, *COMPILED], opt_level="3", group_name="mixing_kb")
                except (Exception, SystemExit) as exc:  # a mypy that finds fault with the source exits
                    print(f"mypyc cannot compile {', '.join(COMPILED)} ({exc!r}): it stays plain Python",
                          file=sys.stderr)
                    self.distribution.ext_modules = []
        super().finalize_options()

    def run(self):
        try:
            super().run()
        except (CCompilerError, ExecError, PlatformError) as exc:
            print(f"could not compile {', '.join(COMPILED)} ({exc}): it stays plain Python", file=sys.stderr)


class _Placeholder(Extension):
    """What tells setuptools there are modules to compile; BuildOrStayPure puts mypyc's in their place."""


def _placeholders():
    if os.environ.get("MIXING_KB_PURE_PYTHON"):
        return []
    return [_Placeholder(path[:-3].replace("/", "."), [path]) for path in COMPILED]


setup(
    cmdclass={"build_py": BuildWithVendor, "sdist": SdistWithVendor, "build_ext": BuildOrStayPure},
    ext_modules=_placeholders(),
)
