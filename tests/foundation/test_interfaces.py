"""Every interface of wam_learning_msgs round-trips through DDS on loopback with non-default values."""

import importlib
import pathlib

import pytest
from fill import differences, filled
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import wait_until

MSGS_SHARE = (
    pathlib.Path(__file__).resolve().parents[2]
    / 'ros_ws'
    / 'install'
    / 'wam_learning_msgs'
    / 'share'
    / 'wam_learning_msgs'
)
MESSAGES = sorted(p.stem for p in (MSGS_SHARE / 'msg').glob('*.msg'))
SERVICES = sorted(p.stem for p in (MSGS_SHARE / 'srv').glob('*.srv'))


def test_every_declared_interface_is_installed():
    source = pathlib.Path(__file__).resolve().parents[2] / 'src' / 'wam_learning_msgs'
    assert MESSAGES == sorted(p.stem for p in (source / 'msg').glob('*.msg'))
    assert SERVICES == sorted(p.stem for p in (source / 'srv').glob('*.srv'))
    for required in (
        'StartEpisode',
        'CancelEpisode',
        'GetEpisodeStatus',
        'GenerateTrajectory',
        'FitDemonstration',
        'ExecuteRollouts',
        'StartRecording',
    ):
        assert required in SERVICES
    for required in ('EpisodeProgress', 'EpisodeResult', 'DmpParameters'):
        assert required in MESSAGES


@pytest.mark.parametrize('name', MESSAGES)
def test_message_round_trip(ros_node, name):
    msg_type = getattr(importlib.import_module('wam_learning_msgs.msg'), name)
    sent = filled(msg_type())
    assert differences(sent, msg_type()), 'the filled message must differ from the default'
    received = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    topic = f'round_trip_{name.lower()}'
    ros_node.create_subscription(msg_type, topic, received.append, qos)
    publisher = ros_node.create_publisher(msg_type, topic, qos)
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.05)  # noqa: E731
    assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0, spin)
    publisher.publish(sent)
    assert wait_until(lambda: received, 10.0, spin), f'{name} not received'
    assert differences(sent, received[0]) == []


@pytest.mark.parametrize('name', SERVICES)
def test_service_round_trip(ros_node, name):
    srv_type = getattr(importlib.import_module('wam_learning_msgs.srv'), name)
    request = filled(srv_type.Request())
    response = filled(srv_type.Response())
    assert differences(request, srv_type.Request()) and differences(response, srv_type.Response())
    seen = []

    def serve(req, resp):
        seen.append(req)
        for field in response.get_fields_and_field_types():
            setattr(resp, field, getattr(response, field))
        return resp

    service_name = f'round_trip_{name.lower()}'
    ros_node.create_service(srv_type, service_name, serve)
    client = ros_node.create_client(srv_type, service_name)
    spin = lambda: ros_node.executor_for_test.spin_once(timeout_sec=0.05)  # noqa: E731
    assert wait_until(client.service_is_ready, 10.0, spin)
    future = client.call_async(request)
    assert wait_until(future.done, 10.0, spin), f'{name} call timed out'
    assert differences(request, seen[0]) == []
    assert differences(response, future.result()) == []
