"""Test-session setup, run by pytest before any test module is imported.

ROS 2 isolation: every test and every process a test starts inherits
  * ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (forced, whatever the caller's
    environment says: tests must never discover or talk to other hosts), and
  * a per-session ROS_DOMAIN_ID derived from this process' pid, so that two
    test sessions running at once on the machine do not see each other's nodes.
rcl reads these variables when a context/node is created, but they are set
here, at conftest import time, before any test module can import rclpy.
"""

import os
import sys
import warnings

import pytest

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)  # `from helpers import wait_for` in test modules

import helpers  # noqa: E402


def _session_domain_id():
    # ROS 2 documents 0..101 as the safe ROS_DOMAIN_ID range on Linux (higher
    # ids map Fast DDS' ports, 7400 + 250 * id + ..., into the ephemeral port
    # range 32768-60999).  Use 1..100: not 0, the default every stray ROS
    # process on the machine uses, and not the crowded edge 101.
    override = os.environ.get("TELEOP_TEST_ROS_DOMAIN_ID")
    if override:
        return int(override)
    # the first id from 1 + pid % 100 on that no teleop run holds (the launchers' lock
    # files, teleop_bringup.launch.domain), held for the whole session: test sessions running side
    # by side never share a domain (a launch inside the session then reports the domain as
    # shared, which it is, with this session)
    global _DOMAIN_LOCK
    from teleop_bringup.launch import domain
    start = os.getpid() % 100
    for i in range(100):
        d = 1 + (start + i) % 100
        fd = domain.try_lock(d)
        if fd is not None:
            _DOMAIN_LOCK = fd
            return d
    return 1 + start


_DOMAIN_LOCK = None


if "rclpy" in sys.modules:  # pragma: no cover - would be a plugin's doing
    warnings.warn("rclpy was imported before test/conftest.py set up the ROS "
                  "environment", RuntimeWarning)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_STATIC_PEERS"] = ""
# Deprecated since Jazzy; if set it competes with the range above.
os.environ.pop("ROS_LOCALHOST_ONLY", None)
ROS_DOMAIN_ID = _session_domain_id()
os.environ["ROS_DOMAIN_ID"] = str(ROS_DOMAIN_ID)


def pytest_report_header(config):
    return (f"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
            f"ROS_DOMAIN_ID={ROS_DOMAIN_ID}")


@pytest.fixture
def wait_for():
    """The :func:`helpers.wait_for` polling helper, as a fixture."""
    return helpers.wait_for


@pytest.fixture
def ros_context():
    """An rclpy context of the test's own, initialised, shut down after the test."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope="session")
def ros_domain_id():
    return ROS_DOMAIN_ID
