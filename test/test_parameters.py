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
from teleop_bringup.recorder.node import RecorderNode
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


def _flat(section: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in section.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def test_rcl_reads_the_params_file_back_as_written(tmp_path):
    """teleop-launch's params file, read by rcl (not PyYAML): every value of every node as
    written, a string a string. The run id 224049504813e113 (16 hex digits, as
    secrets.token_hex makes them) was a double to rcl when written plain; the master refused
    it, 1 launch in about 1,300 (a fresh-clone CI run)."""
    import yaml

    from teleop_bringup.launch.params import write_params
    from teleop_scenario.config import load_scenario
    run_id = "224049504813e113"
    path = tmp_path / "params.yaml"
    write_params(path, load_scenario("config/planar2.yaml"), "lockstep", tmp_path / "x.mcap",
                 tmp_path, run_id=run_id)
    written = yaml.safe_load(path.read_text())
    assert set(written) == {"teleop_master", "teleop_slave", "teleop_channel",
                            "teleop_recorder"}
    for name, section in written.items():
        want = _flat(section["ros__parameters"])
        ctx = rclpy.Context()
        rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
        try:
            node = rclpy.create_node(name, context=ctx,
                                     automatically_declare_parameters_from_overrides=True)
            got = {k: node.get_parameter(k).value for k in want}
            node.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)
        assert got["run_id"] == run_id, name
        bad = {k: (want[k], got[k]) for k in want if not _same(want[k], got[k])}
        assert not bad, f"{name}: {bad}"


def _same(written, read) -> bool:
    """The value rcl read is the one written, of the same type (an array as a list)."""
    if isinstance(written, list):
        return [type(x) for x in read] == [type(x) for x in written] and list(read) == written
    return type(read) is type(written) and read == written
