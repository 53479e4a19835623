"""Plain facts, the bottom layer: env constants and ``*Params``, sizes and ids, the draw layout, trace lengths and
powers, mapping tables and the Mario game's constants.

Torch- and numba-free, and importing nothing of the project but this package (pyproject.toml's import-linter
contract checks it): the compiled kernels above read their constants only from here, so numba's source stamp
covers exactly ``kernels/`` and ``facts/`` (``kernels/_numba_cache.py``).
"""
