"""Callbacks that never raise into the executor.

An exception escaping a timer, subscription, service or parameter callback ends rclpy.spin() and
so the node. A guarded callback logs it and answers what its kind allows: a service a response
with success false, an on-set parameter callback a refusal with the reason.
"""
from __future__ import annotations

import functools
import traceback
from typing import Callable

from rcl_interfaces.msg import SetParametersResult


def _log(node, what: str, exc: Exception):
    if not node.context.ok():
        return  # shutting down (Ctrl-C): the context went away under the callback, not an error
    node.get_logger().error(f"{what} failed: {type(exc).__name__}: {exc}")
    node.get_logger().debug(traceback.format_exc())


def guarded(node, what: str, fn: Callable) -> Callable:
    """For timers, subscriptions and post-set parameter callbacks: log, return None."""
    @functools.wraps(fn)
    def call(*args):
        try:
            return fn(*args)
        except Exception as exc:
            _log(node, what, exc)
    return call


def guarded_service(node, what: str, fn: Callable) -> Callable:
    """For services whose response has success and message (std_srvs Trigger, SetBool)."""
    @functools.wraps(fn)
    def call(request, response):
        try:
            return fn(request, response)
        except Exception as exc:
            _log(node, what, exc)
            response.success, response.message = False, f"internal error: {type(exc).__name__}: {exc}"
            return response
    return call


def guarded_validator(node, what: str, fn: Callable) -> Callable:
    """For on-set parameter callbacks: an exception refuses the change, with the reason."""
    @functools.wraps(fn)
    def call(params):
        try:
            return fn(params)
        except Exception as exc:
            _log(node, what, exc)
            return SetParametersResult(successful=False,
                                       reason=f"internal error: {type(exc).__name__}: {exc}")
    return call
