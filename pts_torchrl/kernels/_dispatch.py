"""Compile-time dispatch on a kernel record's type: one generic loop, specialised per env and per source.

A protocol function (a stub such as :func:`pts_torchrl.kernels.env_kernel.step`, made one by :func:`protocol`)
is overloaded once (``numba.extending.overload``, inlined where it is called): for a call whose first argument
is a record, it compiles the plain function that record's class registered with :func:`implements`. Numba
compiles the calling loop once per combination of record types, so the loop is written once and each
specialisation runs only its own code.
"""
from __future__ import annotations

import functools
import inspect

from numba import types
from numba.core.dispatcher import Dispatcher
from numba.extending import overload

_IMPLEMENTATIONS: dict = {}


def implements(stub, record_class):
    """Register the decorated function as ``stub``'s implementation for records of ``record_class``: a plain
    function (compiled inline), or a compiled one (called as it is, through a forwarder of ``stub``'s parameters)."""
    def register(fn):
        if isinstance(fn, Dispatcher):  # one compiled to be inlined anyway is inlined as its plain function
            inlined = fn.targetoptions.get("inline") == "always"
            _IMPLEMENTATIONS[stub, record_class] = fn.py_func if inlined else _forwarder(stub, fn)
        else:
            _IMPLEMENTATIONS[stub, record_class] = fn
        return fn
    return register


def _forwarder(stub, dispatcher):
    """``def forward(<stub's parameters>): return dispatcher(<them>)``: numba compiles a plain function of the
    stub's signature, and a compiled callee keeps its own options (inlining, NRT)."""
    params = ", ".join(inspect.signature(stub).parameters)
    namespace = {"dispatcher": dispatcher}
    exec(f"def forward({params}):\n    return dispatcher({params})\n", namespace)  # noqa: S102 (our own names)
    return namespace["forward"]


def protocol(stub):
    """A protocol function of ``stub``'s name, signature and docstring (its body never runs): in compiled code it
    dispatches on its first argument's record class; called from Python it refuses."""
    @functools.wraps(stub)
    def dispatching(*args):
        raise NotImplementedError(f"{stub.__name__} is a protocol function of compiled code; call it from njit code")

    def typer(record, *args):
        if isinstance(record, types.BaseNamedTuple):
            return _IMPLEMENTATIONS.get((dispatching, record.instance_class))
        return None  # numba reports that no implementation matches
    typer.__signature__ = inspect.signature(stub)  # numba checks the typer's parameters against the stub's
    overload(dispatching, inline="always")(typer)
    return dispatching
