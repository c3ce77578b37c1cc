"""The one place that chooses the executor and how to spin it.

rclpy 7.1.6 (the Jazzy wheels): ``EventsExecutor.spin()`` dispatches no callbacks
and ignores SIGINT, ``MultiThreadedExecutor`` livelocks, and
``spin_until_future_complete(timeout)`` does not return on its timeout while work
is always ready. A loop of bounded ``spin_once`` calls on the EventsExecutor
works and lets rclpy's SIGINT/SIGTERM handler end it (test_executor_spin.py).
"""
import rclpy
from rclpy.executors import SingleThreadedExecutor

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # pragma: no cover - older rclpy
    EventsExecutor = None

SPIN_SLICE_S = 0.1


def make_executor(context=None, kind='events'):
    """EventsExecutor (about 6x the single-threaded one here), else single-threaded."""
    if kind == 'events' and EventsExecutor is not None:
        return EventsExecutor(context=context)
    if kind in ('events', 'single'):
        return SingleThreadedExecutor(context=context)
    raise ValueError("executor kind must be 'events' or 'single', got %r" % (kind,))


def spin(executor, context=None, until=None, slice_s=SPIN_SLICE_S):
    """Spin until the context shuts down (SIGINT/SIGTERM) or ``until()`` is true.

    Returns normally on shutdown; KeyboardInterrupt and ExternalShutdownException
    are the caller's to catch (main() does).
    """
    ok = (context.ok if context is not None else rclpy.ok)
    while ok():
        executor.spin_once(timeout_sec=slice_s)
        if until is not None and until():
            return
