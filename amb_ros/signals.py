"""The stop signals of a node or a stack, read between callbacks (no ROS here: the
core engine's command uses it without importing rclpy). Only the standard library:
the entry (``amb_ros.entry``) imports it before site-packages."""

# the signals the entry turned into a KeyboardInterrupt in this process (entry's handler
# appends them), the first of them adopted by the next Signals
TAKEN = []


def signal_taken():
    """The first SIGINT/SIGTERM turned into a KeyboardInterrupt in this process, or None:
    ``Signals`` adopts it when it is installed, so that one swallowed where it could not
    propagate (a weakref callback: entry._unraisable) still stops the run."""
    return TAKEN[0] if TAKEN else None


class Signals:
    """SIGINT/SIGTERM set a flag that the spin loop reads between callbacks: no
    callback is ever cut short by a shut-down context (the traceback "publisher's
    context is invalid" on Ctrl-C), and every further signal is quiet."""

    def __init__(self):
        import signal

        # a signal that came before, where its KeyboardInterrupt could not propagate (in a
        # weakref callback during the imports: entry._unraisable), is this one's too
        self.signum = signal_taken()
        self.old = {s: signal.signal(s, self._handler) for s in (signal.SIGINT,
                                                                  signal.SIGTERM)}

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum

    def restore(self):
        import signal
        for s, h in self.old.items():
            signal.signal(s, h)
