"""The trace structures the fused loop takes, dispatched on the traces record's type (``learner.traces``).

``replacing``: :class:`~pts_torchrl.kernels.traces.LazyTraces`, applied lazily (Singh & Sutton 1996);
``accumulating``: :class:`~pts_torchrl.kernels.accumulating_traces.AccumulatingTraces`, applied eagerly
(``e <- gamma lambda e + 1``). Both modules define the functions below under the same names and signatures;
each name here is a protocol function (:mod:`pts_torchrl.kernels._dispatch`) that compiles the one of the
record's module, so :mod:`pts_torchrl.kernels.agent` and :mod:`pts_torchrl.kernels.step` are written once.
"""
from __future__ import annotations

from pts_torchrl.kernels import accumulating_traces, traces
from pts_torchrl.kernels._dispatch import implements, protocol
from pts_torchrl.kernels.accumulating_traces import AccumulatingTraces
from pts_torchrl.kernels.traces import LazyTraces

NOW = traces.NOW  # ``clock[NOW]``: the step being taken, in both structures
assert accumulating_traces.NOW == NOW


@protocol
def trial_traces(tr, b):
    """Trial ``b``'s views of the traces of B trials."""


@protocol
def begin(tr):
    """Start step ``now``."""


@protocol
def visit(tr, w, w2, x, a):
    """The traces of the active features ``x`` under action ``a`` (replacing: set to 1; accumulating: plus 1)."""


@protocol
def append(tr, k, c):
    """Table ``k``'s update coefficient of step ``now`` (``alpha delta`` or ``beta delta_phi``)."""


@protocol
def end(tr, w, w2, cut):
    """End step ``now``: its update applied (or deferred), then a cut or the decay by ``gamma lambda``."""


@protocol
def value(tr, w, k, x, a, now_k):
    """Table ``k``'s exact ``sum_i w[a, x_i]`` at clock ``now_k``."""


@protocol
def values(tr, w, k, x, now_k, out):
    """:func:`value` of every action into ``out``."""


for _module, _record in ((traces, LazyTraces), (accumulating_traces, AccumulatingTraces)):
    for _stub in (trial_traces, begin, visit, append, end, value, values):
        implements(_stub, _record)(getattr(_module, _stub.__name__))
