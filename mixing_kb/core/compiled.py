"""The modules setup.py compiles with mypyc: their source stays the truth, and a build older than it is refused."""

from __future__ import annotations

import shutil
import sysconfig
from pathlib import Path

__all__ = ["COMPILED", "StaleBuildError", "check_fresh", "compiler_at_hand", "is_compiled"]

COMPILED = ("mixing_kb.core.ontologies.graph", "mixing_kb.core.ontologies.layout")
_SLACK_S = 2.0  # an installer writes a module's .py and its build within moments of each other, in either order


class StaleBuildError(ImportError):
    """A compiled module was built from an older version of its .py."""


def compiler_at_hand() -> bool:
    """Whether setup.py can compile here: this interpreter's C compiler and its headers."""
    compiler = (sysconfig.get_config_var("CC") or "").split()
    headers = Path(sysconfig.get_paths()["include"]) / "Python.h"
    return bool(compiler) and shutil.which(compiler[0]) is not None and headers.is_file()


def is_compiled(file: str) -> bool:
    """Whether the module at file (its __file__) is an extension module rather than its .py."""
    return not file.endswith((".py", ".pyc"))


def check_fresh(file: str) -> None:
    """Refuse a compiled module whose .py changed after it was built: it would run other code than the source."""
    if not is_compiled(file):
        return
    built = Path(file)
    source = built.with_name(built.name.split(".", 1)[0] + ".py")
    try:
        stale = source.stat().st_mtime > built.stat().st_mtime + _SLACK_S
    except OSError:
        return  # no source beside it (an installed wheel may leave it out): nothing to be out of date with
    if stale:
        raise StaleBuildError(
            f"{built.name} was compiled from an older {source.name}: run `pip install -e .` (make install) to "
            f"compile it again, or delete {built.name} to run the source as it is"
        )
