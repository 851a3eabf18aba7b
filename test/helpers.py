"""Small helpers shared by the tests (importable as ``from helpers import ...``;
conftest.py puts this directory on sys.path)."""

import time

__all__ = ["WaitTimeout", "wait_for"]


class WaitTimeout(AssertionError):
    """Raised by :func:`wait_for` when the predicate stays false until the deadline."""


def wait_for(predicate, timeout=5.0, *, interval=0.01, spin=None, message=None,
             raise_on_timeout=True):
    """Poll ``predicate()`` until it returns something truthy or ``timeout`` s pass.

    Returns that truthy value.  On timeout raises :class:`WaitTimeout` (an
    AssertionError, so pytest reports a plain failure), or returns the last
    falsy value if ``raise_on_timeout`` is false.

    ``spin``: optional callable run before every check instead of sleeping,
    e.g. ``lambda: executor.spin_once(timeout_sec=0.01)`` so that ROS callbacks
    are processed while waiting.  Without it the loop sleeps ``interval`` s.
    The predicate is always checked once more at the deadline, and at least once.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            break
        if spin is not None:
            spin()
        else:
            time.sleep(min(interval, max(0.0, deadline - time.monotonic())))
    value = predicate()
    if value or not raise_on_timeout:
        return value
    what = message or getattr(predicate, "__name__", repr(predicate))
    raise WaitTimeout(f"timed out after {timeout:g} s waiting for {what}")


def assert_spec_refused(spec: dict, tmp_path, capsys, message: str) -> None:
    """teleop-study refuses ``spec`` with one line containing ``message`` (exit 2) before
    any point runs: no output folder is made."""
    import yaml
    from teleop_analysis.study import cli
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    assert cli.main([str(path), "--serial", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out").exists()
