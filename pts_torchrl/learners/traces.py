"""How long a replacing eligibility trace lives under a threshold (Singh & Sutton 1996)."""
from __future__ import annotations


def trace_length(gamma_lambda: float, threshold: float, max_length: int = 10_000) -> int:
    """Steps a trace lives: ``1 + max{k : (gamma lambda)^k >= threshold}``, the decays it survives."""
    if not 0.0 <= gamma_lambda <= 1.0 or not 0.0 < threshold <= 1.0:
        raise ValueError(f"need 0 <= gamma*lambda <= 1 and 0 < threshold <= 1, got {gamma_lambda}, {threshold}")
    length, value = 1, gamma_lambda
    while value >= threshold and length < max_length:
        length, value = length + 1, value * gamma_lambda
    if value >= threshold:
        raise ValueError(
            f"traces with gamma*lambda={gamma_lambda} stay above threshold={threshold} for more than {max_length} "
            "steps; raise trace_threshold or lower lambda"
        )
    return length
