"""End to end in the sim: teach, record, fit, replay.

Free drive with the virtual teacher while the recorder writes MCAP, the file fitted by
/dmp/fit_demonstration, then replayed onto the sim arms.
"""

import numpy as np
from nav_msgs.msg import Path
from ros_harness import resting_spin, wait_until
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from wam_dmp_node.core.files.demo_sources import load_joint_state_demo
from wam_dmp_node.core.files.mcap_reader import read_info
from wam_sim_bridge.core.world import default_start

ARMS = ('left', 'right')


# Every node on the bridge's sim time, as in the sim profile: the demonstration does not depend on
# how busy the machine is (tests/sim/test_teacher.py).
def test_teach_record_fit_replay(ros_node, cell_client, processes, tmp_path):
    spin = resting_spin(ros_node.executor_for_test)
    latest = {}
    for arm in ARMS:
        ros_node.create_subscription(
            JointState, f'/{arm}/wam/joint_states', lambda m, arm=arm: latest.__setitem__(arm, np.array(m.position)), 10
        )
    processes.start('wam_sim_bridge', 'sim_bridge')
    processes.start('wam_dmp_node', 'dmp')
    processes.start('wam_dmp_node', 'recorder', ros_args=('-p', f'output_dir:={tmp_path}', '-p', 'use_sim_time:=true'))
    client = cell_client(('record', 'stop', 'fit'))
    assert wait_until(lambda: len(latest) == 2, 60.0, spin)
    assert client.wait_answering(client.clients, 60.0)

    demo = tmp_path / 'teach.mcap'
    guiding = []
    ros_node.create_subscription(Path, '/left/wam/teacher_path', guiding.append, 10)
    teacher = processes.start(
        'wam_sim_bridge', 'virtual_teacher', ros_args=('-p', 'duration:=4.0', '-p', 'prepare_speed_fraction:=0.6')
    )
    # The demonstration is the guided motion: record from the teacher's first push on.
    assert wait_until(lambda: bool(guiding), 120.0, spin), processes.log(teacher)
    started = client.call('record', path=str(demo))
    assert started.success, started.message
    assert wait_until(lambda: teacher.poll() is not None, 120.0, spin), processes.log(teacher)
    assert teacher.returncode == 0, processes.log(teacher)
    stopped = client.call('stop')
    assert stopped.success and str(demo) in stopped.message
    info = read_info(demo)
    assert info.complete and info.message_counts['/left/wam/joint_states'] > 1500

    for arm in ARMS:
        fit = client.call('fit', mcap_file=str(demo), topic=f'/{arm}/wam/joint_states', dt=0.02)
        assert fit.success, fit.message
        assert fit.rms_error < 0.01, fit.message
        assert list(fit.parameters.joint_names) == [f'wam_j{i}' for i in range(1, 8)]

    # Move the arms away, then replay the file onto them: they must end where the demonstration ended.
    final = {arm: load_joint_state_demo(demo, f'/{arm}/wam/joint_states')[1][-1] for arm in ARMS}
    for arm in ARMS:
        assert np.max(np.abs(latest[arm] - final[arm])) < 0.02
    go_home = {arm: ros_node.create_client(Trigger, f'/{arm}/wam/go_home') for arm in ARMS}
    for arm, client in go_home.items():
        assert wait_until(client.service_is_ready, 10.0, spin)
        future = client.call_async(Trigger.Request())
        assert wait_until(future.done, 10.0, spin) and future.result().success
    # go_home has ended (the arms rest at home): the replay starts from where they stand.
    home = default_start()
    assert wait_until(lambda: all(np.max(np.abs(latest[a] - home)) < 0.01 for a in ARMS), 60.0, spin)
    assert all(np.max(np.abs(latest[a] - final[a])) > 0.3 for a in ARMS)
    replay = processes.start(
        'wam_dmp_node', 'replay', ros_args=('-p', f'file:={demo}', '-p', 'mode:=trajectory', '-p', 'use_sim_time:=true')
    )
    assert wait_until(lambda: replay.poll() is not None, 120.0, spin), processes.log(replay)
    assert replay.returncode == 0, processes.log(replay)
    assert wait_until(lambda: all(np.max(np.abs(latest[a] - final[a])) < 0.02 for a in ARMS), 60.0, spin), {
        a: np.max(np.abs(latest[a] - final[a])) for a in ARMS
    }
