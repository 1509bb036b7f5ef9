"""Property-based fuzzing of every service, action and command topic of the sim cell (docs/design.md §11).

One cell (sim bridge, dmp, learner, recorder) serves every example. Requests mix valid, boundary and
invalid values: NaN, inf, huge, negative, empty, duplicate and mismatched fields, uint32 extremes, and
paths to folders, devices, a FIFO, symlinks, truncated or corrupt MCAP and text files. After every
example: each process is alive, the request was answered within its bound, a refused request changed
nothing (the arms did not move, no file was written or overwritten) and an accepted one did what it
should.
"""

from __future__ import annotations

import collections
import functools
import hashlib
import itertools
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from demo_files import write_slow_demo
from fuzz_settings import ANSWER_BOUND, PER_POINT, examples, still
from geometry_msgs.msg import WrenchStamped
from hypothesis import example, given
from hypothesis import strategies as st
from nav_msgs.msg import Path as PathMsg
from ros_harness import ProcessGroup
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from wam_cell_description import driver_interface as driver
from wam_cell_description.kinematics import ARMS, JOINT_LOWER, JOINT_NAMES, JOINT_UPPER, Cell, flange_positions
from wam_cell_description.motion import sampled_min_jerk_move
from wam_cell_description.ros.conversions import joint_state_arrays, path_msg, stamp_seconds, trajectory_msg
from wam_cell_description.ros.parameters import MESSAGE_LIMITS
from wam_dmp_node.core.files.mcap_reader import read_info
from wam_dmp_node.core.learning.demonstration import min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import fit_dmp
from wam_dmp_node.core.learning.parameters import parameters_of
from wam_dmp_node.ros.conversions import parameters_to_msg
from wam_learning_msgs.action import LearnEpisode
from wam_learning_msgs.msg import BimanualTrajectory
from wam_learning_msgs.srv import (
    CancelEpisode,
    ExecuteRollouts,
    FitDemonstration,
    GenerateTrajectory,
    GetEpisodeStatus,
    StartEpisode,
    StartRecording,
)
from wam_sim_bridge.core.world import default_start
from wam_sim_bridge.sim_bridge_node import PATH_QOS

WORK_BOUND = {'generate': 10.0, 'fit': 10.0, 'rollouts': 60.0}  # ... or, for big legal work, within these
START = default_start()
STEP = np.array([0.05, 0.05, 0.05, -0.05, 0.05, 0.05, 0.05])  # a small move from START inside the limits
STATE_TOPICS = driver.topics(driver.JOINT_STATES)

FLOATS = st.one_of(
    st.sampled_from([0.0, -0.0, 1e-9, -1.0, 0.5, 1.0, 3.0, 1e3, 1e308, -1e308, math.nan, math.inf, -math.inf]),
    st.floats(allow_nan=True, allow_infinity=True),
)
UINT32 = st.sampled_from([0, 1, 2, 3, 7, 10, 200, 201, 1000, 1001, 2**31, 2**32 - 1])
TEXT = st.one_of(
    st.sampled_from(['', 'x' * 5000, ' ', '../..', '/']),
    st.text(st.characters(codec='utf-8', min_codepoint=1, exclude_categories=['Cs']), max_size=30),
)
# Stand-ins the fixture resolves to files of every kind.
FILE_KINDS = [
    'valid',
    'link_to_valid',
    'truncated',
    'corrupt',
    'empty',
    'text',
    'thesis_garbage',
    'folder',
    'folder.mcap',
    'fifo',
    'dev_null',
    'dev_zero',
    'link_to_zero',
    'dangling',
    'missing',
    'too_big',
    'long',
]


# -- the cell -----------------------------------------------------------------------------------


@dataclass
class FuzzCell:
    """The running cell, a client, what it watches, and the checks every example ends with."""

    client: object
    node: object
    spin: object
    group: ProcessGroup
    procs: dict
    root: Path
    files: dict[str, str]
    count: object
    positions: dict = field(default_factory=dict)
    stamps: dict = field(default_factory=dict)
    done: dict = field(default_factory=dict)
    starts: collections.Counter = field(default_factory=collections.Counter)  # arm -> moves begun (done fell)
    rejections: list = field(default_factory=list)
    fresh: itertools.count = field(default_factory=itertools.count)

    def ask(self, kind: str, request, bound: float):
        """Send a request; (response, seconds it took). The request must be answered within bound."""
        client = self.client.clients[kind]
        started = time.monotonic()
        future = client.call_async(request)
        if not self.client.wait_until(future.done, bound):
            client.remove_pending_request(future)
            pytest.fail(f'{client.srv_name}: no answer within {bound:g} s to {str(request)[:600]}')
        return future.result(), time.monotonic() - started

    def alive(self) -> None:
        for name, proc in self.procs.items():
            assert proc.poll() is None, f'{name} died:\n{self.group.log(proc)[-3000:]}'

    def snapshot(self) -> dict:
        """Every file under the cell's folders and the fuzz files: size, mtime and content hash."""
        state = {}
        for path in sorted(self.root.rglob('*')):
            if path.is_symlink() or not path.is_file():
                state[str(path)] = 'link' if path.is_symlink() else 'folder' if path.is_dir() else 'special'
            elif path.stat().st_size < 1_000_000:
                state[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
            else:
                state[str(path)] = (path.stat().st_size, path.stat().st_mtime_ns)
        return state

    def arms_at_rest(self, timeout: float = 10.0) -> dict:
        """Both arms' joint positions once neither is moving: done, and settled (a move ends within 0.02 rad)."""
        deadline = time.monotonic() + timeout
        assert self.client.wait_until(lambda: all(self.done.get(arm) for arm in ARMS), timeout), 'an arm kept moving'
        while True:
            if still(self.positions, self.stamps, self.client.wait_until):
                return {arm: self.positions[arm].copy() for arm in ARMS}
            assert time.monotonic() < deadline, 'an arm did not settle'

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.spin()

    def unchanged(self, arms_before: dict, files_before: dict | None = None) -> None:
        for arm in ARMS:
            moved = float(np.max(np.abs(self.positions[arm] - arms_before[arm])))
            assert moved < 2e-3, f'{arm} arm moved {moved:.4f} rad'
        if files_before is not None:
            assert self.snapshot() == files_before, 'a refused request changed files'


def _make_files(folder: Path) -> dict[str, str]:
    folder.mkdir(parents=True)
    valid = folder / 'valid.mcap'
    write_slow_demo(valid, 'via_point', 3.0, {'left': STATE_TOPICS['left']}, {'left': JOINT_NAMES})
    data = valid.read_bytes()
    (folder / 'truncated.mcap').write_bytes(data[: len(data) // 2])
    corrupt = bytearray(data)
    for i in range(len(corrupt) // 3, len(corrupt) // 3 + 64):
        corrupt[i] ^= 0xFF
    (folder / 'corrupt.mcap').write_bytes(bytes(corrupt))
    (folder / 'empty.mcap').write_bytes(b'')
    (folder / 'text.mcap').write_text('not a recording\n')
    (folder / 'garbage.txt').write_text('1 2 3\nx y\n')
    (folder / 'folder').mkdir()
    (folder / 'folder.mcap').mkdir()
    os.mkfifo(folder / 'fifo.mcap')
    (folder / 'link_to_valid.mcap').symlink_to(valid)
    (folder / 'link_to_zero.mcap').symlink_to('/dev/zero')
    (folder / 'dangling.mcap').symlink_to(folder / 'nowhere.mcap')
    with open(folder / 'too_big.mcap', 'wb') as big:
        big.truncate(200 * 1024 * 1024)  # sparse: over every max_file_bytes, costs no disk
    names = {
        'valid': valid,
        'link_to_valid': folder / 'link_to_valid.mcap',
        'truncated': folder / 'truncated.mcap',
        'corrupt': folder / 'corrupt.mcap',
        'empty': folder / 'empty.mcap',
        'text': folder / 'text.mcap',
        'thesis_garbage': folder / 'garbage.txt',
        'folder': folder / 'folder',
        'folder.mcap': folder / 'folder.mcap',
        'fifo': folder / 'fifo.mcap',
        'dev_null': '/dev/null',
        'dev_zero': '/dev/zero',
        'link_to_zero': folder / 'link_to_zero.mcap',
        'dangling': folder / 'dangling.mcap',
        'missing': folder / 'missing.mcap',
        'too_big': folder / 'too_big.mcap',
        'long': folder / ('x' * 300) / 'y.mcap',
    }
    return {kind: str(path) for kind, path in names.items()}


@pytest.fixture(scope='module')
def cell(tmp_path_factory, fuzz_counts):
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    from wam_bringup.cell_client import CellClient

    root = tmp_path_factory.mktemp('fuzz')
    files = _make_files(root / 'files')
    group = ProcessGroup(tmp_path_factory.mktemp('fuzz_logs'))
    procs = {
        'sim_bridge': group.start('wam_sim_bridge', 'sim_bridge'),
        'dmp': group.start('wam_dmp_node', 'dmp'),
        'learner': group.start('wam_dmp_node', 'learner', ros_args=('-p', f'output_dir:={root / "episodes"}')),
        'recorder': group.start(
            'wam_dmp_node',
            'recorder',
            ros_args=('-p', f'output_dir:={root / "recordings"}', '-p', 'type_wait_timeout:=1.0'),
        ),
    }
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('fuzz_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin() -> None:
        executor.spin_once(timeout_sec=0.02)

    client = CellClient(node, spin)
    fuzz = FuzzCell(client, node, spin, group, procs, root, files, fuzz_counts)
    for arm in ARMS:

        def on_state(msg, arm=arm):
            fuzz.positions[arm] = joint_state_arrays(msg, JOINT_NAMES)[0]
            fuzz.stamps[arm] = stamp_seconds(msg.header.stamp)  # sim time: the bridge stamps its ticks

        def on_done(msg, arm=arm):
            if fuzz.done.get(arm) and not msg.data:
                fuzz.starts[arm] += 1
            fuzz.done[arm] = msg.data

        node.create_subscription(JointState, STATE_TOPICS[arm], on_state, 10)
        node.create_subscription(Bool, driver.topic(arm, driver.MOVE_IS_DONE), on_done, 10)
    node.create_subscription(String, '/sim_bridge/rejections', lambda m: fuzz.rejections.append(m.data), 100)
    fuzz.publishers = {
        arm: node.create_publisher(JointTrajectory, driver.topic(arm, driver.JOINT_TRAJECTORY), 10) for arm in ARMS
    }
    fuzz.teacher_path = {
        arm: node.create_publisher(PathMsg, driver.topic(arm, driver.TEACHER_PATH), PATH_QOS) for arm in ARMS
    }
    fuzz.teacher_wrench = {
        arm: node.create_publisher(WrenchStamped, driver.topic(arm, driver.TEACHER_WRENCH), 1) for arm in ARMS
    }
    fuzz.drivers = {
        (arm, name): node.create_client(kind, driver.topic(arm, name))
        for arm in ARMS
        for name, kind in ((driver.GO_HOME, Trigger), (driver.HOLD_JOINT_POS, SetBool), (driver.GRAVITY_COMP, SetBool))
    }
    fuzz.learn_action = ActionClient(node, LearnEpisode, '/learner/learn')
    try:
        logs = lambda: '\n'.join(group.log(p)[-2000:] for p in procs.values())  # noqa: E731
        assert client.wait_answering(client.clients, 90.0), logs()
        assert client.wait_until(fuzz.learn_action.server_is_ready, 30.0), logs()
        assert client.wait_until(lambda: len(fuzz.positions) == 2 and len(fuzz.done) == 2, 30.0), logs()
        yield fuzz
        fuzz.alive()
    finally:
        fuzz.learn_action.destroy()
        client.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        group.stop_all()


# -- dmp: generate_trajectory -------------------------------------------------------------------


def _move(q_from: np.ndarray, q_to: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A min-jerk move sampled at times (equally spaced, at least 3) from times[0]."""
    span = float(times[-1] - times[0])
    return sampled_min_jerk_move(q_from, q_to, span, span / (len(times) - 1))


@functools.cache
def _base_parameters():
    demo = min_jerk_demonstration(START, START + STEP, duration=1.0, dt=0.01, joint_names=JOINT_NAMES)
    return parameters_to_msg(parameters_of(fit_dmp(demo)))


@st.composite
def dmp_parameters(draw):
    base = _base_parameters()
    msg = type(base)()
    for name in msg.get_fields_and_field_types():
        setattr(msg, name, getattr(base, name))
    d = len(msg.joint_names)
    for _ in range(draw(st.integers(0, 2))):
        what = draw(
            st.sampled_from(
                ['weights', 'scale', 'num_basis', 'names', 'start', 'goal', 'duration', 'dt', 'latent', 'gains', 'v0']
            )
        )
        if what == 'weights':
            size = draw(st.sampled_from([0, len(msg.weights) - 1, len(msg.weights), 64 * 201]))
            msg.weights = [draw(FLOATS)] * size
        elif what == 'scale':
            msg.weights = [w * draw(st.sampled_from([1e3, 1e9, 1e300, -1e6])) for w in msg.weights]
        elif what == 'num_basis':
            msg.num_basis = draw(UINT32)
        elif what == 'names':
            msg.joint_names = draw(
                st.sampled_from(
                    [[], ['a'] * d, [f'j{i}' for i in range(d)], ['x' * 5000] * d, [f'j{i}' for i in range(65)]]
                )
            )
        elif what in ('start', 'goal'):
            value = draw(FLOATS)
            setattr(msg, what, [value] * draw(st.sampled_from([d, d - 1, 0, d + 1])))
        elif what == 'v0':
            msg.start_velocity = [draw(FLOATS)] * d
        elif what == 'duration':
            msg.duration = draw(st.one_of(FLOATS, st.sampled_from([1e-9, 0.02, 29.99, 30.0, 31.0, 1e6])))
        elif what == 'dt':
            msg.dt = draw(st.one_of(FLOATS, st.sampled_from([1e-9, 0.001, 0.002, 0.01, 0.5])))
        elif what == 'latent':
            msg.latent_dims = draw(UINT32)
            msg.coordination_matrix = [draw(FLOATS)] * draw(st.sampled_from([0, d, d * 2, d * d]))
        else:
            setattr(msg, draw(st.sampled_from(['alpha_z', 'beta_z', 'alpha_x'])), draw(FLOATS))
    return msg


@given(
    sets=st.one_of(
        st.lists(dmp_parameters(), max_size=3),
        st.builds(lambda m: [m] * 33, dmp_parameters()),
    )
)
def test_generate_trajectory(cell, sets):
    before = cell.snapshot()
    response, took = cell.ask('generate', GenerateTrajectory.Request(parameters=sets), WORK_BOUND['generate'])
    cell.count('dmp/generate_trajectory', response.success)
    if response.success:
        assert len(response.trajectories) == len(sets)
        for msg, trajectory in zip(sets, response.trajectories):
            assert len(trajectory.points) == round(msg.duration / msg.dt)
            values = np.array([p.positions for p in trajectory.points] + [p.velocities for p in trajectory.points])
            assert np.all(np.isfinite(values))
    else:
        assert response.message and took <= ANSWER_BOUND, f'{response.message[:200]}: {took:.2f} s'
        assert cell.snapshot() == before
    cell.alive()


# -- dmp: fit_demonstration ---------------------------------------------------------------------


def _demonstration(points: int = 51, span: float = 1.0):
    if points < 3:
        return trajectory_msg(JOINT_NAMES, np.linspace(0.0, span, points), np.tile(START, (points, 1)))
    times = np.linspace(0.0, span, points)
    positions, velocities = _move(START, START + STEP, times)
    return trajectory_msg(JOINT_NAMES, times, positions, velocities)


@st.composite
def fit_requests(draw):
    request = FitDemonstration.Request()
    source = draw(st.sampled_from(['trajectory', 'trajectory', 'file']))
    if source == 'trajectory':
        shape = draw(st.sampled_from(['valid', 'valid', 'short', 'empty', 'many', 'long_span']))
        demo = {
            'valid': lambda: _demonstration(),
            'short': lambda: _demonstration(2),
            'empty': lambda: _demonstration(0),
            'many': lambda: _demonstration(30_001, 20.0),
            'long_span': lambda: _demonstration(51, 1e6),
        }[shape]()
        if demo.points:
            fault = draw(st.sampled_from(['none', 'none', 'nan', 'huge', 'time', 'size', 'names']))
            point = demo.points[draw(st.integers(0, len(demo.points) - 1))]
            if fault == 'nan':
                point.positions[0] = math.nan
            elif fault == 'huge':
                point.positions = [draw(st.sampled_from([1e3, 1e308, -1e308]))] * 7
            elif fault == 'time':
                point.time_from_start = demo.points[0].time_from_start
            elif fault == 'size':
                point.positions = list(point.positions)[:6]
            elif fault == 'names':
                demo.joint_names = draw(st.sampled_from([[], ['a'] * 7, ['x' * 5000] * 7]))
        request.demonstration = demo
    else:
        request.mcap_file = draw(st.sampled_from(FILE_KINDS))  # resolved by the test
        request.topic = draw(st.sampled_from([STATE_TOPICS['left'], STATE_TOPICS['right'], '', '/nope', 'x' * 5000]))
    request.dt = draw(st.one_of(st.just(0.0), FLOATS, st.sampled_from([1e-9, 0.002, 0.02])))
    request.num_basis = draw(st.one_of(st.just(0), UINT32))
    request.regularization = draw(st.one_of(st.just(0.0), FLOATS))
    request.alpha_z = draw(st.one_of(st.just(0.0), FLOATS))
    return request


@given(request=fit_requests())
def test_fit_demonstration(cell, request):
    if request.mcap_file:
        request.mcap_file = cell.files[request.mcap_file]
    before = cell.snapshot()
    response, took = cell.ask('fit', request, WORK_BOUND['fit'])
    cell.count('dmp/fit_demonstration', response.success)
    if response.success:
        params = response.parameters
        assert np.all(np.isfinite(params.weights)) and len(params.weights) == len(params.joint_names) * params.num_basis
        assert math.isfinite(response.rms_error) and response.rms_error >= 0.0 and response.time_scale >= 1.0
    else:
        bound = ANSWER_BOUND + PER_POINT * len(request.demonstration.points)
        assert response.message and took <= bound, f'{response.message[:200]}: {took:.2f} s'
    assert cell.snapshot() == before, 'a fit wrote files'
    cell.alive()


# -- learner: start_episode, cancel_episode, get_status -----------------------------------------


@st.composite
def episode_requests(draw):
    return StartEpisode.Request(
        task=draw(st.sampled_from(['via_point', 'via_point', 'symmetric_via_points', '', 'nope', 'x' * 5000])),
        algorithm=draw(st.sampled_from(['', 'reps', 'wmlps', 'pi-bb', 'cma-es', 'bogus'])),
        regime=draw(st.sampled_from(['', 'thesis', 'robot', 'x' * 5000])),
        reduction=draw(st.sampled_from(['', 'none', 'coordination', 'symmetry', 'pca'])),
        latent_dims=draw(st.sampled_from([0, 1, 2, 7, 8, 2**32 - 1])),
        num_updates=draw(st.sampled_from([1, 2, 3, 0, 1001, 2**32 - 1])),
        rollouts_per_update=draw(st.sampled_from([2, 5, 10, 0, 1, 1001, 2**32 - 1])),
        epsilon=draw(st.sampled_from([0.0, 0.5, 1e-9, -1.0, 11.0, math.nan, math.inf])),
        backend=draw(st.sampled_from(['', 'kinematic', 'kinematic', 'sim', 'hardware', 'x' * 5000])),
        seed=draw(UINT32),
        demo_file=draw(st.sampled_from(['', '', ''] + FILE_KINDS)),
        resume_from=draw(
            st.sampled_from(['', '', '', '', 'folder', 'valid', 'corrupt', 'dev_zero', 'fifo', 'missing'])
        ),
    )


def _files_of(cell: FuzzCell, request) -> None:
    """Resolve a start's file stand-ins (demo_file, resume_from) to the fixture's files."""
    for name in ('demo_file', 'resume_from'):
        if getattr(request, name):
            setattr(request, name, cell.files[getattr(request, name)])


def _folders(episodes: Path) -> set:
    return set(episodes.iterdir()) if episodes.exists() else set()


@given(request=episode_requests())
def test_start_episode(cell, request):
    _files_of(cell, request)
    episodes = cell.root / 'episodes'
    folders_before = _folders(episodes)
    arms_before = cell.arms_at_rest()
    response, took = cell.ask('learn', request, ANSWER_BOUND)
    cell.count('learner/start_episode', response.accepted)
    if response.accepted:
        cell.ask('cancel', CancelEpisode.Request(episode_id=response.episode_id), ANSWER_BOUND)
        result = cell.client.wait_result(response.episode_id, 60.0)
        assert result.state in ('succeeded', 'cancelled'), result.message
        assert (episodes / response.episode_id / 'config.json').is_file()
        assert result.updates_done <= (request.num_updates or 10**6)
    else:
        assert response.message
        assert _folders(episodes) == folders_before
    cell.unchanged(arms_before)  # no backend drives the live arms here
    cell.alive()


@given(request=episode_requests())
def test_learn_action(cell, request):
    """The LearnEpisode action: every goal accepted; a refused one aborted at once with its reason."""
    goal = LearnEpisode.Goal(**{name: getattr(request, name) for name in request.get_fields_and_field_types()})
    _files_of(cell, goal)
    episodes = cell.root / 'episodes'
    folders_before = _folders(episodes)
    arms_before = cell.arms_at_rest()
    sent = cell.learn_action.send_goal_async(goal)
    assert cell.client.wait_until(sent.done, ANSWER_BOUND), 'the goal was not answered'
    handle = sent.result()
    assert handle.accepted, 'every goal is accepted (a refused one is aborted with its reason)'
    outcome = handle.get_result_async()
    if not cell.client.wait_until(outcome.done, ANSWER_BOUND):  # it runs: cancel it
        cancel = handle.cancel_goal_async()
        assert cell.client.wait_until(cancel.done, ANSWER_BOUND), 'the cancel was not answered'
        assert cell.client.wait_until(outcome.done, 60.0), 'a cancelled goal did not end'
    result = outcome.result().result.result
    refused = result.state == 'refused'
    cell.count('learner/learn', not refused)
    if refused:
        assert outcome.result().status == GoalStatus.STATUS_ABORTED and result.message
        assert len(result.task) <= len(request.task) and len(result.message) < 10_000
        assert _folders(episodes) == folders_before
    else:
        assert result.state in ('succeeded', 'cancelled'), result.message
        assert (episodes / result.episode_id / 'config.json').is_file()
    cell.unchanged(arms_before)
    cell.alive()


@given(episode_id=TEXT)
def test_cancel_and_status(cell, episode_id):
    for kind, request, interface, answered in (
        ('cancel', CancelEpisode.Request(episode_id=episode_id), 'learner/cancel_episode', lambda r: r.success),
        ('status', GetEpisodeStatus.Request(episode_id=episode_id), 'learner/get_status', lambda r: r.found),
    ):
        response, took = cell.ask(kind, request, ANSWER_BOUND)
        cell.count(interface, answered(response))
        assert response.message or answered(response)
        if kind == 'cancel':
            assert not response.success, 'nothing runs, nothing to cancel'
    cell.alive()


# -- recorder: start, stop ----------------------------------------------------------------------

RECORD_PATHS = [
    'default',
    'new',
    'new',
    'nested',
    'existing',
    'folder',
    'dev_null',
    'dangling',
    'link_to_valid',
    'proc',
    'long',
    'nul',
    'named',
    'named',
]
VALID_RECORD_PATHS = ('default', 'new', 'nested', 'nul', 'named')
# A file name of any characters but '/' and NUL, at most 160 bytes in UTF-8: always a new file's name.
FILE_STEMS = st.text(
    st.characters(codec='utf-8', min_codepoint=1, exclude_categories=['Cs'], exclude_characters='/'), max_size=40
)
PUBLISHED = sorted(set(STATE_TOPICS.values()) | set(driver.topics(driver.POSE).values()))
TOPIC_SETS = [
    [],
    [STATE_TOPICS['left']],
    [STATE_TOPICS['left'], STATE_TOPICS['right']],
    [STATE_TOPICS['left']] * 2,
    ['/nope'],
    ['bad name'],
    ['~/x', '//'],
    [f'/t{i}' for i in range(65)],
    ['x' * 5000],
]


RECORD_TOPICS = st.one_of(
    st.sampled_from(TOPIC_SETS),
    st.lists(st.sampled_from(PUBLISHED), min_size=1, max_size=4),
    st.lists(st.one_of(st.sampled_from(PUBLISHED), TEXT), min_size=1, max_size=4),
)


@given(path=st.sampled_from(RECORD_PATHS), stem=FILE_STEMS, topics=RECORD_TOPICS)
def test_start_and_stop_recording(cell, path, stem, topics):
    """A new file of the published topics is recorded; any other request is refused and changes nothing."""
    n = next(cell.fresh)
    special = {
        'named': str(cell.root / 'recordings_fuzz' / f'named_{n}_{stem}.mcap'),
        'default': '',
        'new': str(cell.root / 'recordings_fuzz' / f'new_{n}.mcap'),
        'nested': str(cell.root / 'recordings_fuzz' / f'deep_{n}' / 'a' / 'b.mcap'),
        'existing': cell.files['valid'],
        'proc': '/proc/self/nope.mcap',
        'nul': str(cell.root / 'recordings_fuzz' / f'ctrl\u0001{n}\u0002.mcap'),
    }
    resolved = special[path] if path in special else cell.files[path]
    before = cell.snapshot()
    response, took = cell.ask('record', StartRecording.Request(path=resolved, topics=topics), 1.0 + ANSWER_BOUND)
    cell.count('recorder/start', response.success)
    stop, _ = cell.ask('stop', Trigger.Request(), ANSWER_BOUND)
    cell.count('recorder/stop', stop.success)
    if path in VALID_RECORD_PATHS and set(topics) <= set(PUBLISHED):
        assert response.success, f'{resolved!r} {topics}: {response.message}'
    if response.success:
        assert stop.success, stop.message
        assert path in VALID_RECORD_PATHS, f'{path} accepted: {response.message}'
        # As the recorder names them: generated text such as 'rosout' is a topic every node publishes.
        expected = {cell.node.resolve_topic_name(t.strip()) for t in topics} if topics else set(PUBLISHED)
        if expected & set(STATE_TOPICS.values()):  # an arm's joint states: the cell as a robot too
            expected |= {'/robot_description', '/tf_static', '/tf'}
        assert set(read_info(response.path).channels) == expected
        if path != 'default':
            assert response.path == resolved, (response.path, resolved)
        Path(response.path).unlink()  # read: kept out of the next examples' snapshots
    else:
        assert response.message and not stop.success
        assert cell.snapshot() == before, f'refused ({response.message}) but files changed'
    cell.alive()


# -- sim bridge: execute_rollouts ---------------------------------------------------------------


def _arm_command(kind: str, arm_start: np.ndarray = START):
    times = np.linspace(0.0, 0.4, 21)
    if kind == 'empty':
        return JointTrajectory()
    target = arm_start + np.array([0.05, 0.05, 0.05, -0.05, 0.05, 0.05, 0.05])
    positions, velocities = _move(arm_start, target, times)
    msg = trajectory_msg(JOINT_NAMES, times, positions, velocities)
    if kind == 'nan':
        msg.points[3].positions[2] = math.nan
    elif kind == 'fast':
        fast = _move(arm_start, arm_start + 1.0, times)
        msg = trajectory_msg(JOINT_NAMES, times, *fast)
    elif kind == 'outside':
        msg.points[-1].positions = [10.0] * 7
    elif kind == 'names':
        msg.joint_names = ['j1'] * 7
    elif kind == 'forever':
        msg.points[-1].time_from_start.sec = 2**31 - 1
    elif kind == 'many':
        msg = trajectory_msg(JOINT_NAMES, np.linspace(0.0, 100.0, 30_001), np.tile(arm_start, (30_001, 1)))
    return msg


ARM_COMMANDS = ['valid', 'valid', 'empty', 'nan', 'fast', 'outside', 'names', 'forever', 'many']


@st.composite
def rollout_requests(draw):
    def rollout():
        return BimanualTrajectory(
            left=_arm_command(draw(st.sampled_from(ARM_COMMANDS))),
            right=_arm_command(draw(st.sampled_from(ARM_COMMANDS))),
        )

    count = draw(st.sampled_from([0, 1, 1, 2, 3, 257]))
    if count == 257:  # over max_rollouts_per_batch; small ones, or the message alone would be a gigabyte
        small = BimanualTrajectory(left=_arm_command(draw(st.sampled_from(['valid', 'empty']))))
        rollouts = [small] * count
    else:
        rollouts = [rollout() for _ in range(count)]
    sample_dt = draw(st.sampled_from([0.0, 0.0, 0.002, 0.01, 0.001, -1.0, math.nan, math.inf, 100.0]))
    return ExecuteRollouts.Request(rollouts=rollouts, sample_dt=sample_dt)


@given(request=rollout_requests())
def test_execute_rollouts(cell, request):
    arms_before = cell.arms_at_rest()
    response, took = cell.ask('rollouts', request, WORK_BOUND['rollouts'])
    cell.count('sim_bridge/execute_rollouts', response.success)
    if response.success:
        assert len(response.measured) == len(response.valid) == len(request.rollouts)
        for rollout, valid, measured in zip(request.rollouts, response.valid, response.measured):
            if valid:
                for arm in ARMS:
                    assert np.all(np.isfinite([p.positions for p in getattr(measured, arm).points]))
    else:
        points = sum(len(r.left.points) + len(r.right.points) for r in request.rollouts)
        assert response.message and took <= ANSWER_BOUND + PER_POINT * points, f'{response.message[:200]}: {took:.2f} s'
    cell.unchanged(arms_before)  # batches run in a world of their own
    cell.alive()


# -- sim bridge: each arm's joint_trajectory, go_home, hold_joint_pos, gravity_comp ---------------

LIVE_COMMANDS = [
    'valid',
    'valid',
    'empty',
    'nan',
    'fast',
    'outside',
    'names',
    'far',
    'forever',
    'many',
    'late',
    'bytes',
]
OVER_MESSAGE_BOUND = MESSAGE_LIMITS['max_message_bytes'][0] + 4096  # bytes: a message refused unread


def over_bound_trajectory(names=JOINT_NAMES) -> JointTrajectory:
    """A joint_trajectory of one point whose positions alone are over max_message_bytes."""
    point = JointTrajectoryPoint()
    point.positions.frombytes(bytes(OVER_MESSAGE_BOUND))
    return JointTrajectory(joint_names=list(names), points=[point])


def _live_command(kind: str, q_now: np.ndarray, delta: np.ndarray):
    if kind == 'bytes':
        return over_bound_trajectory(), None
    if kind == 'far':
        return _arm_command('valid', q_now + 0.2), None
    times = np.linspace(0.0, 0.8, 41)
    target = np.clip(START + delta, START - 0.08, START + 0.08)
    if kind == 'late':  # the first point later than now: allowed, the arm waits at its pose
        times = times + 0.2
    if kind in ('valid', 'late'):
        positions, velocities = _move(q_now, target, times)
        return trajectory_msg(JOINT_NAMES, times, positions, velocities), target
    return _arm_command(kind, q_now), None


@given(
    arm=st.sampled_from(ARMS),
    kind=st.sampled_from(LIVE_COMMANDS),
    delta=st.lists(st.floats(-0.08, 0.08), min_size=7, max_size=7).map(np.array),
)
@example(arm='right', kind='bytes', delta=np.zeros(7))  # in CI too: refused unread, naming its limit
@examples(ci=3)  # a move of the arm each when valid
def test_joint_trajectory(cell, arm, kind, delta):
    delta[1], delta[3] = abs(delta[1]), -abs(delta[3])  # j2 and j4 start at a joint limit
    arms_before = cell.arms_at_rest()
    seen = len(cell.rejections)
    command, target = _live_command(kind, arms_before[arm], delta)
    starts = cell.starts[arm]
    cell.publishers[arm].publish(command)
    interface = f'{arm}/wam/joint_trajectory'
    if target is not None:
        # A done of the move before would pass for this one's end while it has not begun (a 'late' one
        # waits 0.2 s): the next example then saw the arm move. Its end follows its own start.
        arrived = lambda: (  # noqa: E731
            cell.starts[arm] > starts and cell.done[arm] and np.max(np.abs(cell.positions[arm] - target)) < 0.02
        )
        assert cell.client.wait_until(lambda: arrived() or len(cell.rejections) > seen, 10.0), 'not followed'
        assert len(cell.rejections) == seen, cell.rejections[seen:]
        cell.count(interface, True)
    else:
        rejected = lambda: any(r.startswith(f'{arm}:') for r in cell.rejections[seen:])  # noqa: E731
        bound = ANSWER_BOUND + PER_POINT * len(command.points)  # the bridge converts each point first
        assert cell.client.wait_until(rejected, bound), f'{kind} command not rejected in {bound:g} s'
        if kind == 'bytes':
            assert any('max_message_bytes' in r for r in cell.rejections[seen:]), cell.rejections[seen:]
        cell.count(interface, False)
        cell.spin_for(0.2)
        cell.unchanged(arms_before)
    cell.alive()


TEACHER_PATHS = [
    'path',
    'path',
    'empty_path',
    'nan_path',
    'far_path',
    'unordered_path',
    'long_path',
    'many_poses',
    'bytes_path',
]
LIFTS = st.floats(0.01, 0.03)  # m: the valid hand path lifts the flange this much


def _back_home(cell: FuzzCell, arm: str) -> None:
    """go_home, and wait until the arm is there (its move_is_done may still tell of the last move)."""
    _driver_call(cell, arm, driver.GO_HOME, None)
    home = lambda: cell.done[arm] and np.max(np.abs(cell.positions[arm] - START)) < 0.02  # noqa: E731
    assert cell.client.wait_until(home, 30.0), f'go_home did not bring the {arm} arm back'
    cell.arms_at_rest()


def _teacher_path(kind: str, now: float, start: np.ndarray, lift: np.ndarray, index: int) -> PathMsg:
    """A hand path of ``kind`` in sim time from ``now``, starting at the flange position ``start``.

    The valid one starts 1.5 s ahead: the bridge may still be converting the 100 001 poses of the
    example before, and a path that arrives after its end is (rightly) nothing to follow.
    """
    lead = 1.5 if kind == 'path' else 0.2
    times = now + lead + np.linspace(0.0, 0.4, 41)
    points = start + np.linspace(0.0, 1.0, 41)[:, None] * lift
    if kind == 'empty_path':
        times, points = times[:0], points[:0]
    elif kind == 'nan_path':
        points[index, index % 3] = math.nan
    elif kind == 'far_path':
        points[-1] = [0.0, 0.0, 50.0]
    elif kind == 'unordered_path':
        times = times[::-1].copy()
    elif kind == 'long_path':
        times = now + 0.2 + np.linspace(0.0, 1000.0, 41)
    elif kind == 'many_poses':
        times = now + 0.2 + np.linspace(0.0, 100.0, 100_001)
        points = np.broadcast_to(start, (100_001, 3))
    msg = path_msg(times, points, 'world')
    if kind == 'bytes_path':
        msg.header.frame_id = 'x' * OVER_MESSAGE_BOUND
    return msg


@given(arm=st.sampled_from(ARMS), kind=st.sampled_from(TEACHER_PATHS), height=LIFTS, index=st.integers(0, 40))
@example(arm='left', kind='bytes_path', height=0.02, index=0)  # in CI too: refused unread
@examples(ci=1)  # about 2 s each (the arm moves, or the refusal is watched past the path's end)
def test_teacher_path(cell, arm, kind, height, index):
    """The teaching hand's path: a valid one pulls the flange along it; a bad one moves nothing."""
    arms_before = cell.arms_at_rest()
    seen = len(cell.rejections)
    base = Cell().base(arm)
    flange = flange_positions(arms_before[arm], base=base)
    interface = f'{arm}/wam/teacher_path'
    lift = np.array([0.0, 0.0, height])
    path = _teacher_path(kind, cell.stamps[arm], flange, lift, index)
    cell.teacher_path[arm].publish(path)
    if kind == 'path':
        cell.count(interface, True)
        lifted = lambda: np.linalg.norm(flange_positions(cell.positions[arm], base=base) - flange - lift) < 5e-3  # noqa: E731
        assert cell.client.wait_until(lifted, 10.0), flange_positions(cell.positions[arm], base=base) - flange
        end = stamp_seconds(path.poses[-1].header.stamp)
        assert cell.client.wait_until(lambda: cell.stamps[arm] > end + 0.05, 10.0)  # the hand lets go
        _driver_call(cell, arm, driver.HOLD_JOINT_POS, True)
        _back_home(cell, arm)
    else:
        cell.count(interface, kind == 'empty_path')
        if kind != 'empty_path':  # an empty path is the hand letting go
            naming = 'max_message_bytes' if kind == 'bytes_path' else ''
            _teaching_input_refused(cell, arm, seen, ANSWER_BOUND + PER_POINT * len(path.poses), naming)
        cell.spin_for(0.8)  # past the path's start and end
        cell.unchanged(arms_before)
    cell.alive()


FORCES = st.lists(
    st.one_of(st.sampled_from([0.0, 5.0, 300.0, 1e6, 1e308, -1e308]), st.floats(allow_nan=False, allow_infinity=False)),
    min_size=3,
    max_size=3,
)


@given(arm=st.sampled_from(ARMS), force=FORCES, bad=st.sampled_from([None, None, math.nan, math.inf, -math.inf]))
@example(arm='right', force=[0.0, 0.0, 0.0], bad=math.nan)
@example(arm='left', force=[1e308, -1e308, 1e308], bad=None)  # its norm overflows: still a full push
@examples(ci=1)
def test_teacher_wrench(cell, arm, force, bad):
    """The teaching hand's wrench: a finite force is clipped to a push; a non-finite one moves nothing."""
    arms_before = cell.arms_at_rest()
    seen = len(cell.rejections)
    interface = f'{arm}/wam/teacher_wrench'
    wrench = WrenchStamped()
    wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z = force[:2] + [force[2] if bad is None else bad]
    cell.teacher_wrench[arm].publish(wrench)
    if bad is None:  # clipped to teacher_max_force for teacher_force_timeout: a push, not a throw
        cell.count(interface, True)
        deflection, inside = 0.0, True
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            cell.spin()
            deflection = max(deflection, float(np.max(np.abs(cell.positions[arm] - arms_before[arm]))))
            inside &= bool(
                np.all((cell.positions[arm] > JOINT_LOWER - 0.05) & (cell.positions[arm] < JOINT_UPPER + 0.05))
            )
        # 100 N for 0.1 s swings a holding arm's joints by up to 2.5 rad from the start pose, inside its
        # limits, and the hold brings it back (the physics alone, the 26 directions); unclipped, 1e308 N
        # would wreck the physics. (No lower bound: the wrench topic is best effort, as a hand's force
        # stream is; one may be lost.)
        assert np.all(np.isfinite(cell.positions[arm])) and inside, (
            f'pushed {deflection:.4f} rad, to {cell.positions[arm]}'
        )
        if deflection > 1e-3:
            _back_home(cell, arm)
    else:
        cell.count(interface, False)
        _teaching_input_refused(cell, arm, seen, ANSWER_BOUND)
        cell.spin_for(0.3)  # three times the force's duration
        cell.unchanged(arms_before)
    cell.alive()


def _teaching_input_refused(cell: FuzzCell, arm: str, seen: int, bound: float, naming: str = '') -> None:
    """The bridge reports the dropped path or wrench within ``bound``, its reason naming ``naming``.

    Waiting for it also keeps the next example's path from queueing behind this one's conversion.
    """

    def refused() -> bool:
        return any(r.startswith(f'{arm}: ') and 'teacher' in r and naming in r for r in cell.rejections[seen:])

    assert cell.client.wait_until(refused, bound), f'no rejection of the {arm} teaching input in {bound:g} s'


DRIVER_ACTIONS = [
    (driver.GO_HOME, None),
    (driver.HOLD_JOINT_POS, True),
    (driver.HOLD_JOINT_POS, False),
    (driver.GRAVITY_COMP, True),
    (driver.GRAVITY_COMP, False),
]


def _driver_call(cell: FuzzCell, arm: str, name: str, data):
    client = cell.drivers[(arm, name)]
    assert cell.client.wait_until(client.service_is_ready, 10.0)
    future = client.call_async(Trigger.Request() if data is None else SetBool.Request(data=data))
    assert cell.client.wait_until(future.done, ANSWER_BOUND), f'{arm} {name}: no answer'
    response = future.result()
    cell.count(f'wam/{name}', response.success)
    assert response.success, response.message
    return response


@given(actions=st.lists(st.tuples(st.sampled_from(ARMS), st.sampled_from(DRIVER_ACTIONS)), max_size=4))
@examples(ci=4)  # up to four moves of the arms each
def test_driver_services(cell, actions):
    cell.arms_at_rest()
    state = {arm: {'hold': True, 'gravity': True} for arm in ARMS}
    for arm, (name, data) in actions:
        _driver_call(cell, arm, name, data)
        if name == driver.HOLD_JOINT_POS:
            state[arm]['hold'] = data
        elif name == driver.GRAVITY_COMP:
            state[arm]['gravity'] = data
        else:
            state[arm]['hold'] = True
    falling = [arm for arm in ARMS if not state[arm]['hold'] and not state[arm]['gravity']]
    if falling:  # free drive without gravity compensation: the arm sags
        start = {arm: cell.positions[arm].copy() for arm in falling}
        cell.spin_for(0.5)
        for arm in falling:
            assert np.max(np.abs(cell.positions[arm] - start[arm])) > 1e-3, f'{arm} did not move in free drive'
    for arm in ARMS:  # back to the start: gravity compensated, holding, at the start pose
        _driver_call(cell, arm, driver.GRAVITY_COMP, True)
        _driver_call(cell, arm, driver.HOLD_JOINT_POS, True)
        _driver_call(cell, arm, driver.GO_HOME, None)
    home = lambda: all(cell.done[a] and np.max(np.abs(cell.positions[a] - START)) < 0.02 for a in ARMS)  # noqa: E731
    assert cell.client.wait_until(home, 60.0), 'go_home did not bring the arms back'
    cell.alive()


def test_a_flood_of_commands_leaves_the_arm_on_the_last_valid_one(cell):
    """1000 joint_trajectory commands in about a second: the bridge keeps its loop, the last one wins."""
    q_now = cell.arms_at_rest()['left']
    rng = np.random.default_rng(7)
    kinds = [str(k) for k in rng.choice([k for k in LIVE_COMMANDS if k != 'many'], 999)]
    built = {kind: _live_command(kind, q_now, np.zeros(7))[0] for kind in set(kinds)}  # one 16 MB 'bytes' message
    commands = [built[kind] for kind in kinds]
    last, target = _live_command('valid', q_now, np.array([0.06, 0.06, -0.06, -0.06, 0.06, 0.06, 0.06]))
    started = time.monotonic()
    for command in commands + [last]:
        cell.publishers['left'].publish(command)
    sent = time.monotonic() - started
    assert sent < 10.0, f'sending took {sent:.1f} s'
    # The commands queued behind the last are dropped (keep-last), the last one is served: wait for its end.
    arrived = lambda: cell.done['left'] and np.max(np.abs(cell.positions['left'] - target)) < 0.02  # noqa: E731
    assert cell.client.wait_until(arrived, 60.0), cell.positions['left'] - target
    cell.alive()
    for arm in ARMS:
        _driver_call(cell, arm, driver.GO_HOME, None)
    cell.arms_at_rest(30.0)


def test_the_reported_cases_are_refused_up_front(cell):
    """The requests that once killed, froze or exhausted a node: each refused at once, naming its limit."""
    base = _base_parameters()
    tiny_dt = type(base)(**{name: getattr(base, name) for name in base.get_fields_and_field_types()})
    tiny_dt.dt = 1e-9  # 10^9 steps: once a 74.5 GiB allocation that killed the dmp node
    huge_goal = type(base)(**{name: getattr(base, name) for name in base.get_fields_and_field_types()})
    huge_goal.goal = [1e308] * 7  # once accepted
    cases = [
        ('generate', GenerateTrajectory.Request(parameters=[tiny_dt]), 'max_trajectory_steps'),
        ('generate', GenerateTrajectory.Request(parameters=[huge_goal]), 'joint limits'),
        (
            'learn',
            StartEpisode.Request(task='via_point', num_updates=2**32 - 1, rollouts_per_update=2**32 - 1),
            'max_updates',
        ),
        ('fit', FitDemonstration.Request(demonstration=_demonstration(100_000, 200.0)), 'max_demonstration_points'),
        ('rollouts', ExecuteRollouts.Request(rollouts=[BimanualTrajectory()], sample_dt=0.0), 'no points'),
    ]
    for kind, request, reason in cases:
        points = len(request.demonstration.points) if kind == 'fit' else 0
        response, took = cell.ask(kind, request, ANSWER_BOUND + PER_POINT * points)
        accepted = getattr(response, 'success', getattr(response, 'accepted', None))
        assert accepted is False and reason in response.message, (kind, response.message)
    cell.alive()
