"""The dmp node as a process: trajectories equal the core's, bad requests are refused, it keeps serving."""

import numpy as np
import pytest

from wam_cell_description.ros.conversions import trajectory_arrays
from wam_dmp_node.core.learning.demonstration import min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, fit_dmp
from wam_dmp_node.core.learning.parameters import parameters_of
from wam_dmp_node.ros.conversions import parameters_to_msg, rollout_to_msg
from wam_learning_msgs.srv import FitDemonstration, GenerateTrajectory


@pytest.fixture
def dmp_service(cell_client, processes):
    proc = processes.start('wam_dmp_node', 'dmp')
    client = cell_client(('generate', 'fit'))
    assert client.wait_answering(client.clients, 30.0), processes.log(proc)

    def call(kind, request):
        future = client.clients[kind].call_async(request)
        assert client.wait_until(future.done, 30.0), f'{kind}: no response'
        return future.result()

    yield call
    assert proc.poll() is None, 'the dmp node died during the test'


def _demo_model():
    demo = min_jerk_demonstration(np.zeros(7), np.ones(7))
    return fit_dmp(demo, DmpConfig())


def test_batch_generation_equals_the_core(dmp_service):
    model = _demo_model()
    rng = np.random.default_rng(3)
    thetas = model.theta0 + rng.normal(0.0, 20.0, (3, model.num_params))
    request = GenerateTrajectory.Request(parameters=[parameters_to_msg(parameters_of(model, th)) for th in thetas])
    response = dmp_service('generate', request)
    assert response.success, response.message
    expected = model.integrate(thetas)
    assert len(response.trajectories) == 3
    for k, trajectory in enumerate(response.trajectories):
        t, pos, vel, acc = trajectory_arrays(trajectory)
        assert list(trajectory.joint_names) == list(model.joint_names)
        np.testing.assert_allclose(t, model.t, atol=1e-9)
        np.testing.assert_allclose(pos, expected.positions[k], atol=1e-12)
        np.testing.assert_allclose(vel, expected.velocities[k], atol=1e-12)
        np.testing.assert_allclose(acc, expected.accelerations[k], atol=1e-12)


def _bad(mutate):
    msg = parameters_to_msg(parameters_of(_demo_model()))
    mutate(msg)
    return GenerateTrajectory.Request(parameters=[msg])


BAD_REQUESTS = {
    'wrong weight count': lambda m: setattr(m, 'weights', list(m.weights)[:-1]),
    'NaN weight': lambda m: setattr(m, 'weights', [float('nan')] + list(m.weights)[1:]),
    'inf goal': lambda m: setattr(m, 'goal', [float('inf')] + list(m.goal)[1:]),
    'zero duration': lambda m: setattr(m, 'duration', 0.0),
    'negative duration': lambda m: setattr(m, 'duration', -1.0),
    'zero dt': lambda m: setattr(m, 'dt', 0.0),
    'negative dt': lambda m: setattr(m, 'dt', -0.01),
    'joint names do not match the start': lambda m: setattr(m, 'joint_names', list(m.joint_names)[:6]),
    'duplicate joint names': lambda m: setattr(m, 'joint_names', ['wam_j1'] * 7),
    'zero alpha_z': lambda m: setattr(m, 'alpha_z', 0.0),
}


def test_bad_requests_are_refused_and_the_node_keeps_serving(dmp_service):
    for label, mutate in BAD_REQUESTS.items():
        response = dmp_service('generate', _bad(mutate))
        assert not response.success, label
        assert response.message and not response.trajectories, label
    empty = dmp_service('generate', GenerateTrajectory.Request())
    assert not empty.success and 'no parameter sets' in empty.message
    good = dmp_service('generate', _bad(lambda m: None))
    assert good.success and len(good.trajectories) == 1


def test_fit_demonstration_from_a_trajectory(dmp_service):
    demo = min_jerk_demonstration(np.zeros(7), np.ones(7))
    model = fit_dmp(demo, DmpConfig())
    trajectory = rollout_to_msg(
        demo.joint_names,
        demo.dt,
        type(
            'R',
            (),
            {
                'positions': demo.positions[None],
                'velocities': demo.velocities[None],
                'accelerations': demo.accelerations[None],
            },
        )(),
    )
    response = dmp_service('fit', FitDemonstration.Request(demonstration=trajectory, regularization=0.1))
    assert response.success, response.message
    assert response.rms_error < 1e-2
    assert response.rms_error == pytest.approx(model.fit_rms, rel=1e-9)
    np.testing.assert_allclose(response.parameters.weights, model.theta0, rtol=1e-9, atol=1e-9)
    positions_only = FitDemonstration.Request(demonstration=trajectory)
    for point in positions_only.demonstration.points:
        point.velocities, point.accelerations = [], []
    assert dmp_service('fit', positions_only).success
    for bad in (
        FitDemonstration.Request(),
        FitDemonstration.Request(mcap_file='/nonexistent.mcap', topic='/x'),
        FitDemonstration.Request(demonstration=trajectory, dt=-1.0),
    ):
        response = dmp_service('fit', bad)
        assert not response.success and response.message


def test_fit_demonstration_from_an_mcap_recording(dmp_service, tmp_path):
    from demo_files import write_slow_demo

    from wam_dmp_node.core.files.demo_sources import load_mcap_demonstrations

    recording = tmp_path / 'demo.mcap'
    names = {'left': [f'wam_j{i}' for i in range(1, 8)]}
    write_slow_demo(recording, 'via_point', stretch=2.0, topics={'left': '/left/wam/joint_states'}, joint_names=names)
    response = dmp_service(
        'fit', FitDemonstration.Request(mcap_file=str(recording), topic='/left/wam/joint_states', dt=0.02)
    )
    assert response.success, response.message
    demo = load_mcap_demonstrations(recording, {'left': '/left/wam/joint_states'}, dt=0.02)['left']
    model = fit_dmp(demo, DmpConfig())
    assert response.rms_error == pytest.approx(model.fit_rms, rel=1e-9) and response.rms_error < 1e-2
    np.testing.assert_allclose(response.parameters.weights, model.theta0, rtol=1e-9, atol=1e-9)
    missing_topic = dmp_service('fit', FitDemonstration.Request(mcap_file=str(recording), topic='/nothing'))
    assert not missing_topic.success and 'no messages' in missing_topic.message
