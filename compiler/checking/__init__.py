"""The rules of the check pass (``compiler/check.py``), one module per family of instructions.

``context`` is what every rule shares (the program, the world, the diagnostics, the names resolved so far)
and ``state`` the abstract state of the flow analysis; ``files``, ``motions``, ``contacts`` and ``control``
hold one ``check_<instruction>(cx, ins, state) -> State`` each, which ``compiler/check.py`` registers in its
``HANDLERS`` table; ``situations`` and ``expressions`` are what those rules call on their parts.
"""
