"""Joining a Ray cluster is bounded: an unreachable or silent address is a one-line error, never a hang."""
from __future__ import annotations

import socket
import threading
import types

import pytest

from pts_torchrl.executors.ray_executor import RayConnectError, init_ray


def _fake_ray(init):
    return types.SimpleNamespace(init=init)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]  # closed again: nothing listens there


def test_a_refused_address_is_an_error_before_ray_init():
    called = []
    address = f"127.0.0.1:{_free_port()}"
    with pytest.raises(RayConnectError, match=f"cannot reach the Ray cluster at {address}.*ray start --head"):
        init_ray(_fake_ray(lambda **kwargs: called.append(kwargs)), address, timeout=5.0)
    assert called == []


def test_a_ray_init_that_never_returns_is_given_up_after_the_timeout():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    address = f"127.0.0.1:{listener.getsockname()[1]}"
    release = threading.Event()
    try:
        with pytest.raises(RayConnectError, match=f"could not join Ray at {address} within 0.2 s"):
            init_ray(_fake_ray(lambda **kwargs: release.wait()), address, timeout=0.2)
    finally:
        release.set()
        listener.close()


def test_a_reachable_address_joins_and_a_local_ray_starts_directly():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    address = f"ray://127.0.0.1:{listener.getsockname()[1]}"
    calls = []
    try:
        init_ray(_fake_ray(lambda **kwargs: calls.append((kwargs, threading.current_thread().name))), address)
    finally:
        listener.close()
    init_ray(_fake_ray(lambda **kwargs: calls.append((kwargs, threading.current_thread().name))), None)
    assert calls == [({"address": address, "log_to_driver": False}, "ray-init"),
                     ({"address": None, "log_to_driver": False}, threading.current_thread().name)]
