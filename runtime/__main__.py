"""``python -m lmobj.runtime …`` is the ``lmobj`` command."""

from lmobj.compiler.cli import _entry, lmobj_main

_entry(lmobj_main)
