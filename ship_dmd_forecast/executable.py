# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
One ``main()`` behaviour for every executable of the package.

:func:`run_main` runs the body of an executable and maps what ends it to an exit code:

=====================================================  ==========  =========================
outcome of ``body(argv)``                              exit code   stderr
=====================================================  ==========  =========================
returns an int (or None)                               that (0)    nothing
raises :class:`UnreadableInput` or ``ValueError``      2           ``PROG: message`` (1 line)
SIGINT / SIGTERM (``KeyboardInterrupt``, rclpy's       0           nothing
``ExternalShutdownException``, :class:`Stopped`)
``argparse`` error (``SystemExit``)                    its code    argparse's usage text
=====================================================  ==========  =========================

Any other exception propagates (a bug: traceback, exit 1). The module imports no ROS:
``rclpy`` is imported only by :func:`ros_session` and :func:`spin`, which a node's
executable uses like this (the spin_once loop is there because ``EventsExecutor.spin()`` of
rclpy 7.1.6 does not return when the context is shut down by SIGINT/SIGTERM)::

    def _run(argv):
        with ros_session(argv):
            node = ForecasterNode()
            try:
                executor = make_executor(node)
                spin(executor)               # until SIGINT/SIGTERM
            finally:
                node.destroy_node()
        return 0

    def main(args=None):
        return run_main('forecaster', _run, args, handle_sigterm=False)

:func:`spin` also takes ``until`` (a callable, stop when it returns true) and ``on_tick``
(called after every ``spin_once``, e.g. to flush a bag or print a summary).
"""
import contextlib
import signal
import sys

#: Exit code of bad input (argument, unreadable or mistyped bag).
EXIT_BAD_INPUT = 2


class UnreadableInput(ValueError):
    """Input that cannot be used at all: nothing recoverable, not MCAP, wrong message type."""


class Stopped(Exception):
    """Raised by the SIGTERM handler of :func:`run_main` outside ROS: a clean stop."""


def _is_shutdown(error):
    """Return whether ``error`` is rclpy's shutdown exception (without importing rclpy)."""
    return any(cls.__name__ == 'ExternalShutdownException'
               and cls.__module__.startswith('rclpy') for cls in type(error).__mro__)


def _on_sigterm(signum, frame):
    raise Stopped()


def run_main(prog, body, argv=None, handle_sigterm=True):
    """
    Run ``body(argv)`` and return the executable's exit code.

    Parameters
    ----------
    prog : str
        Executable name, prefixed to error messages.
    body : callable
        ``body(argv) -> int or None``; ``argv`` is ``sys.argv`` when ``argv`` is None.
    argv : list of str, optional
        Full command line including the program name.
    handle_sigterm : bool
        Make SIGTERM a clean stop (raise :class:`Stopped`) while ``body`` runs. Pass False
        when ``body`` calls ``rclpy.init``, which installs its own SIGINT/SIGTERM handlers
        (they shut the context down: :func:`spin` then returns).

    Returns
    -------
    int
        0 on success or SIGINT/SIGTERM, 2 on bad input, else what ``body`` returned.

    """
    argv = list(sys.argv if argv is None else argv)
    previous = None
    if handle_sigterm and signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        # outside ROS nothing handles SIGTERM: make it a clean stop like SIGINT
        # (rclpy.init installs its own handler over this one)
        with contextlib.suppress(ValueError):    # not in the main thread
            previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        code = body(argv)
        return 0 if code is None else int(code)
    except (KeyboardInterrupt, Stopped):
        return 0
    except SystemExit as error:
        if isinstance(error.code, str):
            print(error.code, file=sys.stderr)
            return 1
        return int(error.code or 0)
    except ValueError as error:
        message = ' '.join(str(error).split()) or type(error).__name__
        print(f'{prog}: {message}', file=sys.stderr, flush=True)
        return EXIT_BAD_INPUT
    except Exception as error:
        if _is_shutdown(error):
            return 0
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _stop_quietly(signum, frame):
    """SIGINT inside a ROS session: rclpy's handler has already shut the context down."""


@contextlib.contextmanager
def _sigint_leaves_stop_to_rclpy():
    """
    Make SIGINT a no-op at the Python level for the block (where it is the default).

    rclpy's handler, installed by ``rclpy.init`` over Python's, shuts the context down and
    then calls Python's: the default raises ``KeyboardInterrupt`` wherever the main thread
    is, also inside the events executor's hand-over of a message, where pybind11 turns it
    into an unrelated ``RuntimeError`` (an exit 1 at Ctrl-C). The shutdown alone stops
    :func:`spin` and every loop that checks ``rclpy.ok()``.
    """
    previous = None
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        with contextlib.suppress(ValueError):    # not in the main thread
            previous = signal.signal(signal.SIGINT, _stop_quietly)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def ros_session(argv):
    """
    Initialise rclpy for the block and shut it down after; SIGINT stops it by the shutdown.

    Parameters
    ----------
    argv : list of str
        Command line, ROS arguments included.

    """
    import rclpy
    from rclpy.signals import uninstall_signal_handlers
    with _sigint_leaves_stop_to_rclpy():      # before rclpy.init, which chains to it
        rclpy.init(args=argv)
        try:
            yield
        finally:
            rclpy.try_shutdown()
            uninstall_signal_handlers()       # try_shutdown leaves them in place


def spin(executor, until=None, on_tick=None, timeout_s=0.1):
    """
    Spin ``executor`` with ``spin_once`` until shutdown or ``until()`` is true.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Executor holding the node(s).
    until : callable, optional
        Stop (return) when it returns true; checked after every ``spin_once``.
    on_tick : callable, optional
        Called after every ``spin_once`` (at least every ``timeout_s``).
    timeout_s : float
        Timeout of one ``spin_once`` [s].

    Returns
    -------
    bool
        True when ``until`` stopped the loop, False on shutdown (SIGINT/SIGTERM).

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=timeout_s)
            if on_tick is not None:
                on_tick()
            if until is not None and until():
                return True
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:     # RCLError is one
        if rclpy.ok():
            raise
        # a signal shut the context down while spin_once built its wait set: a stop
    return False
