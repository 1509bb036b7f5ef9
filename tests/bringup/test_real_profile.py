"""The real-driver profile through `cell`, against a stand-in for the drivers (no sim bridge).

A robot-backend episode runs end to end on the drivers' own topic and joint names.
"""

import json
import sys
from pathlib import Path

import numpy as np
from demo_files import write_slow_demo

from wam_dmp_node.core.files.mcap_reader import read_messages

HERE = Path(__file__).resolve().parent
NAMES = {arm: [f'{arm}_j{i}' for i in range(1, 8)] for arm in ('left', 'right')}


def test_robot_episode_against_standin_drivers(cell_client, processes, tmp_path):
    driver = processes.start_command([sys.executable, str(HERE / 'standin_driver.py')], 'standin_driver')
    demo = tmp_path / 'demo.mcap'
    # Four times slower than the task's 1 s motion, so that most perturbed rollouts stay within the WAM's
    # velocity limits (the others are rejected before sending, as they must be).
    write_slow_demo(demo, 'via_point', stretch=4.0, topics={'left': '/joint_states'}, joint_names=NAMES)
    cell = processes.start(
        'wam_bringup',
        'cell',
        'real_ros2_control',
        '--set',
        f'learner.output_dir={tmp_path / "episodes"}',
        '--set',
        'learner.start_speed_fraction=0.5',
        # The stand-in is a Python process on a busy test machine, not a 500 Hz driver.
        '--set',
        'learner.state_timeout=5.0',
    )
    learner = cell_client(('learn', 'cancel', 'status'))
    assert learner.wait_answering(learner.clients, 30.0), processes.log(cell)
    response = learner.call(
        'learn', task='via_point', demo_file=str(demo), backend='robot', num_updates=2, rollouts_per_update=3, seed=2
    )
    assert response.accepted, response.message
    result = learner.wait_result(response.episode_id, 180.0)
    assert result.state == 'succeeded', f'{result.message}\n{processes.log(cell)}'
    assert result.updates_done == 2 and np.all(np.isfinite(result.mean_rewards))
    assert np.isfinite(result.initial_reward)
    folder = Path(result.output_dir)
    assert json.loads((folder / 'config.json').read_text())['backend'] == 'robot'
    executed = [m for m in read_messages(folder / 'learned_motion.mcap') if m.topic == '/learned/left/executed']
    commanded = [m for m in read_messages(folder / 'learned_motion.mcap') if m.topic == '/learned/left/commanded']
    assert len(executed) == len(commanded) >= 390  # 3.96 s of demonstration at dt = 0.01
    # The stand-in follows each command exactly, but starts it when it arrives: the recording lags the
    # plan by the transport delay (tens of ms on a busy machine), so compare the shape with a margin
    # and the end, where both have nearly stopped.
    error = max(np.abs(np.subtract(e.message.position, c.message.position)).max() for e, c in zip(executed, commanded))
    assert error < 0.25, f'executed differs from commanded by {error} rad'
    end_error = np.abs(np.subtract(executed[-1].message.position, commanded[-1].message.position)).max()
    assert end_error < 0.1, f'executed motion ends {end_error} rad from the commanded end'
    assert processes.stop(cell) == 0, processes.log(cell)
    assert processes.stop(driver) == 0
