"""Packaging hook: the wheel carries the page's front-end build, copied from node_modules (npm ci)."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
# npm package -> the files of it the page loads, and its licences
VENDOR = {
    "vis-network": ["standalone/umd/vis-network.min.js", "LICENSE-MIT", "LICENSE-APACHE-2.0", "package.json"],
}


class BuildWithVendor(build_py):
    """build_py that also copies the served npm files into mixing_kb/web/vendor of the build."""

    def run(self):
        super().run()
        if self.editable_mode:
            return  # an editable install serves node_modules itself
        for package, files in VENDOR.items():
            for name in files:
                source = ROOT / "node_modules" / package / name
                if not source.is_file():
                    raise SystemExit(f"{source} is missing: run npm ci before building the wheel")
                target = Path(self.build_lib) / "mixing_kb" / "web" / "vendor" / package / name
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(source, target)


setup(cmdclass={"build_py": BuildWithVendor})
