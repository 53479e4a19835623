"""Compile-time dispatch on a kernel record's type: one generic loop, specialised per env and per source.

A protocol function (a stub such as :func:`pts_torchrl.kernels.env_kernel.step`, made one by :func:`protocol`)
is overloaded once (``numba.extending.overload``, inlined where it is called): for a call whose first argument
is a record, it compiles the plain function that record's class registered with :func:`implements`. Numba
compiles the calling loop once per combination of record types, so the loop is written once and each
specialisation runs only its own code.
"""
from __future__ import annotations

import inspect

from numba import types
from numba.extending import overload

_IMPLEMENTATIONS: dict = {}


def implements(stub, record_class):
    """Register the decorated plain function as ``stub``'s implementation for records of ``record_class``."""
    def register(fn):
        _IMPLEMENTATIONS[stub, record_class] = fn
        return fn
    return register


def protocol(stub):
    """Make ``stub`` (its body never runs) dispatch on its first argument's record class, in compiled code."""
    def typer(record, *args):
        if isinstance(record, types.BaseNamedTuple):
            return _IMPLEMENTATIONS.get((stub, record.instance_class))
        return None  # numba reports that no implementation matches
    typer.__signature__ = inspect.signature(stub)  # numba checks the typer's parameters against the stub's
    overload(stub, inline="always")(typer)
    return stub
