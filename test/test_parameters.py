"""Every node parameter has a descriptor: the describe_parameters service (what
`ros2 param describe` calls) returns a description, read-only, for each of them."""

import tempfile
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.srv import DescribeParameters, ListParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from helpers import wait_for
from teleop_bringup.recorder_node import RecorderNode
from teleop_channel.relay_node import RelayNode
from teleop_master.master_node import MasterNode
from teleop_slave.slave_node import SlaveNode

ROS_OWN = {"use_sim_time", "start_type_description_service"}


def _call(node, executor, srv_type, name, request):
    client = node.create_client(srv_type, name)
    wait_for(lambda: client.service_is_ready(), 10.0, spin=lambda: executor.spin_once(0.01))
    future = client.call_async(request)
    wait_for(future.done, 10.0, spin=lambda: executor.spin_once(0.01))
    return future.result()


@pytest.mark.parametrize("make", ["master", "slave", "channel", "recorder"])
def test_every_parameter_is_described(make):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    tmp = tempfile.mkdtemp()
    makers = {
        "master": MasterNode, "slave": SlaveNode, "channel": RelayNode,
        "recorder": lambda **kw: RecorderNode(parameter_overrides=[
            Parameter("bag_path", value=str(Path(tmp) / "x.mcap")),
            Parameter("topics", value=["/x"])], **kw)}
    node = makers[make](context=ctx)
    probe = rclpy.create_node("probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        base = f"/{node.get_name()}"
        names = _call(probe, ex, ListParameters, f"{base}/list_parameters",
                      ListParameters.Request()).result.names
        ours = [n for n in names if n not in ROS_OWN]
        assert len(ours) >= 8
        described = _call(probe, ex, DescribeParameters, f"{base}/describe_parameters",
                          DescribeParameters.Request(names=ours)).descriptors
        assert [d.name for d in described] == ours
        missing = [d.name for d in described if not d.description.strip()]
        assert not missing, f"no description: {missing}"
        assert all(d.read_only for d in described)
        assert all(d.type != 0 for d in described if d.name not in ("types",))
    finally:
        ex.shutdown()
        probe.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
