"""``python -m lmobj.runtime …`` is the ``lmobj`` command."""

from lmobj.compiler.cli import lmobj_main
from lmobj.compiler.command import entry

entry(lmobj_main)
