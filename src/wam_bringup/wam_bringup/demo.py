"""`make demo`: the whole pipeline on the simulated cell, end to end (docs/design.md §13).

1. start the `sim` profile headless (sim bridge, dmp, learner, recorder);
2. the virtual teacher guides both arms in free drive along a two-hand lift, mirror
   symmetric about the cell plane, while the recorder writes it to MCAP;
3. /dmp/fit_demonstration fits DMPs to each arm's recording;
4. /learner/start_episode learns symmetric_via_points from that recording with
   REPS + coordination matrix + symmetry on the sim backend (rollouts executed in
   PyBullet), and, for comparison on the same demonstration, with no reduction,
   coordination only and symmetry on the kinematic backend;
5. results/: the demonstration and learned-motion MCAP files, learning curves, the
   3-D picture of both hands with the fitted mirror plane, summary.md.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from wam_bringup.cell_client import CellClient
from wam_cell_description import driver_interface as driver
from wam_cell_description.kinematics import ARMS
from wam_learning_msgs.msg import EpisodeProgress

TEACHER = {  # the symmetric_via_points demonstration's left-hand lift, played by a person's hands
    'left_start': [0.246, 0.55, -0.05],
    'left_end': [0.211, 0.579, 0.413],
    'arc_height': 0.03,
    'duration': 6.0,
}
SAMPLES = 100  # the demonstration is resampled to the task's 100 steps (via-points at 25/50/75)
SIM_EPISODE = {'num_updates': 15, 'rollouts_per_update': 24}
REDUCTIONS = ('none', 'coordination', 'symmetry')
LABELS = {
    'none': 'REPS, 140 weights',
    'coordination': 'REPS + coordination (r = 4 of 14 joints)',
    'symmetry': 'REPS + coordination + symmetry (leader r = 2)',
}


def log(message: str) -> None:
    print(f'[demo {time.strftime("%H:%M:%S")}] {message}', flush=True)


class DemoWatch:
    """What the demo watches besides the services: joint_states flowing, the teacher guiding."""

    def __init__(self, client: CellClient) -> None:
        from nav_msgs.msg import Path as PathMsg
        from sensor_msgs.msg import JointState

        self.states = {arm: 0 for arm in ARMS}
        self.guiding = False
        client.node.create_subscription(
            PathMsg, driver.topic('left', driver.TEACHER_PATH), lambda _msg: setattr(self, 'guiding', True), 10
        )
        self._node = client.node
        self._counting = []
        for arm in ARMS:
            self._counting.append(
                client.node.create_subscription(
                    JointState,
                    driver.topic(arm, driver.JOINT_STATES),
                    lambda _msg, arm=arm: self.states.__setitem__(arm, self.states[arm] + 1),
                    10,
                )
            )
        client.node.create_subscription(EpisodeProgress, '/learner/progress', self._progress, 100)

    def stop_counting(self) -> None:
        """Drop the joint_states subscriptions: 1000 messages a second cost this process half a core."""
        for subscription in self._counting:
            self._node.destroy_subscription(subscription)
        self._counting = []

    @staticmethod
    def _progress(msg) -> None:
        if msg.update > 0 and msg.state == 'running':
            log(
                f'  update {msg.update:3d}/{msg.num_updates}: reward of the mean {msg.mean_reward:+.5f}, '
                f'samples {msg.sample_reward_mean:+.4f} ± {msg.sample_reward_std:.4f}, '
                f'{msg.rejected_rollouts} rejected, eta {msg.eta:.3g}'
            )


def wait(client: CellClient, predicate, timeout: float, what: str, alive) -> None:
    """client.wait_until, failing the demo with what it waited for."""
    if not client.wait_until(predicate, timeout, what, alive):
        raise RuntimeError(
            f'{"a node of the cell died" if not alive() else f"timed out after {timeout:.0f} s"} waiting for {what}'
        )


def flange_paths(demo_file: Path) -> tuple[np.ndarray, np.ndarray]:
    from wam_cell_description.kinematics import Cell, flange_positions
    from wam_dmp_node.core.files.demo_sources import load_mcap_demonstrations

    demos = load_mcap_demonstrations(demo_file, driver.topics(driver.JOINT_STATES), 0.01)
    cell = Cell()
    return tuple(flange_positions(demos[a].positions, base=cell.base(a)) for a in ARMS)


def learn(client: CellClient, demo_file: Path, reduction: str, backend: str, budget: dict, alive) -> object:
    response = client.call(
        'learn',
        task='symmetric_via_points',
        demo_file=str(demo_file),
        algorithm='reps',
        reduction=reduction,
        backend=backend,
        seed=1,
        **budget,
    )
    if not response.accepted:
        raise RuntimeError(f'/learner/start_episode refused {reduction}: {response.message}')
    log(f'episode {response.episode_id}: {response.message}')
    # A slow 2-core machine takes about 100 s per update of the sim episode: bound the wait at 90 min.
    result = client.wait_result(response.episode_id, 5400.0, alive=alive)
    log(
        f'  {result.state}: reward of the mean {result.initial_reward:+.5f} -> {result.final_reward:+.5f} '
        f'after {result.rollouts_done} rollouts'
    )
    if result.state != 'succeeded':
        raise RuntimeError(f'episode {reduction} {result.state}: {result.message}')
    return result


def run(out: Path) -> int:
    from wam_bringup.cell import Cell, find_executable
    from wam_bringup.profiles import load_profile
    from wam_dmp_node.core.learning.symmetry import choose_variety, fit_all
    from wam_dmp_node.core.plots.curves import plot_learning_curves, read_csv
    from wam_dmp_node.core.plots.motion_plot import plot_recording
    from wam_dmp_node.core.plots.symmetry_plot import plot_symmetry

    started = time.monotonic()
    out.mkdir(parents=True, exist_ok=True)
    demo_file = out / 'demonstration.mcap'
    for stale in [demo_file, out / 'learned_motion.mcap']:
        stale.unlink(missing_ok=True)
    episodes = out / 'episodes'
    profile = load_profile(
        'sim',
        {
            'learner.output_dir': str(episodes),
            'learner.demo_dt': TEACHER['duration'] / SAMPLES,
            'recorder.output_dir': str(out),
        },
    )
    cell = Cell(profile, log_dir=out / 'logs')
    log(f'starting the sim cell ({", ".join(s.name for s in cell.specs)}); node logs in {out / "logs"}')
    cell.start()
    client = CellClient(kinds=('record', 'stop', 'fit', 'learn'))
    watch = DemoWatch(client)
    teacher = None
    alive = lambda: not cell.dead()  # noqa: E731
    try:
        wait(client, lambda: min(watch.states.values()) > 100, 90.0, 'joint_states of both arms', alive)
        watch.stop_counting()
        if not client.wait_answering(client.clients, 90.0):
            raise RuntimeError('the services of the cell do not answer')
        log('cell up: joint_states flowing for both arms, services answering')
        cmd = [str(find_executable('wam_sim_bridge', 'virtual_teacher')), '--ros-args']
        for key, value in TEACHER.items():
            cmd += ['-p', f'{key}:={value}']
        teacher = subprocess.Popen(
            cmd, stdout=open(out / 'logs' / 'virtual_teacher.log', 'w'), stderr=subprocess.STDOUT
        )
        log('the virtual teacher moves both arms to the start of its path, then lets them go in free drive')
        teacher_alive = lambda: alive() and teacher.poll() is None  # noqa: E731
        # The demonstration is the guided motion: recording starts with the teacher's first push.
        wait(client, lambda: watch.guiding, 120.0, 'the teacher to start guiding', teacher_alive)
        response = client.call('record', path=str(demo_file))
        if not response.success:
            raise RuntimeError(f'recorder refused: {response.message}')
        log(f'recording {response.path} while the teacher guides both hands')
        wait(client, lambda: teacher.poll() is not None, TEACHER['duration'] + 60.0, 'the teacher', alive)
        if teacher.returncode != 0:
            raise RuntimeError(f'virtual teacher failed (exit {teacher.returncode}); see logs/virtual_teacher.log')
        stop = client.call('stop')
        log(f'demonstration recorded: {stop.message}')
        pictures = plot_recording(demo_file, out, 'demonstration', frames=8)
        log(f'pictures of the demonstration: {", ".join(p.name for p in pictures)}')

        fits = {}
        for arm in ARMS:
            fit = client.call(
                'fit',
                mcap_file=str(demo_file),
                topic=driver.topic(arm, driver.JOINT_STATES),
                dt=TEACHER['duration'] / SAMPLES,
            )
            if not fit.success:
                raise RuntimeError(f'fit of the {arm} arm failed: {fit.message}')
            fits[arm] = fit.rms_error
            log(f'DMP fit of the {arm} arm: {fit.message}')

        p_left, p_right = flange_paths(demo_file)
        varieties = fit_all(p_left, p_right)
        chosen = choose_variety(varieties)
        plot_symmetry(
            p_left,
            p_right,
            chosen,
            str(out / 'symmetry.png'),
            title='Demonstration: both hands and the fitted mirror variety',
        )
        for kind, variety in varieties.items():
            log(f'symmetry fit {kind:11s}: RMS {variety.rms * 1000:7.2f} mm')
        log(f'chosen: {chosen.kind if chosen else "none"}')

        log('learning symmetric_via_points on the sim backend: REPS + coordination + symmetry')
        main = learn(client, demo_file, 'symmetry', 'sim', SIM_EPISODE, alive)
        shutil.copyfile(Path(main.output_dir) / 'learned_motion.mcap', out / 'learned_motion.mcap')
        pictures = plot_recording(out / 'learned_motion.mcap', out, 'learned_motion', frames=8)
        log(f'pictures of the learned motion: {", ".join(p.name for p in pictures)}')
        plot_learning_curves(
            {'REPS + coordination + symmetry (sim)': read_csv(Path(main.output_dir) / 'progress.csv')},
            out / 'learning_curve_sim.png',
            title='symmetric_via_points on the sim backend (rollouts executed in PyBullet)',
            reference={'demonstration, executed': main.initial_reward},
        )

        log("comparison on the same demonstration, kinematic backend, the task's default budget")
        comparison, curves = {}, {}
        for reduction in REDUCTIONS:
            result = learn(client, demo_file, reduction, 'kinematic', {}, alive)
            comparison[reduction] = result
            curves[LABELS[reduction]] = read_csv(Path(result.output_dir) / 'progress.csv')
        plot_learning_curves(
            curves,
            out / 'learning_curves.png',
            title='symmetric_via_points from the recorded demonstration (kinematic backend)',
            reference={'demonstration': comparison['none'].initial_reward},
        )
        summary = {
            'demonstration': str(demo_file),
            'recording': stop.message,
            'dmp_fit_rms_rad': fits,
            'symmetry': {
                k: {'rms_m': v.rms, 'A': v.A.tolist(), 'b': np.atleast_1d(v.b).tolist()} for k, v in varieties.items()
            },
            'chosen_variety': chosen.kind if chosen else None,
            'sim_episode': {
                'episode': main.episode_id,
                'initial_reward': main.initial_reward,
                'final_reward': main.final_reward,
                'rollouts': main.rollouts_done,
            },
            'kinematic_comparison': {
                r: {
                    'initial_reward': res.initial_reward,
                    'final_reward': res.final_reward,
                    'rollouts': res.rollouts_done,
                }
                for r, res in comparison.items()
            },
            'wall_time_s': time.monotonic() - started,
        }
        (out / 'summary.json').write_text(json.dumps(summary, indent=2))
        write_summary_md(out, summary, chosen)
        log(f'done in {summary["wall_time_s"]:.0f} s; results in {out}')
        return 0
    finally:
        if teacher is not None and teacher.poll() is None:
            teacher.terminate()
            teacher.wait(timeout=10)
        client.close()
        codes = cell.stop()
        log('cell stopped: ' + ', '.join(f'{n} ({c})' for n, c in codes.items()))


def write_summary_md(out: Path, summary: dict, chosen) -> None:
    lines = [
        '# Demo summary',
        '',
        f'- Demonstration: `{Path(summary["demonstration"]).name}` — {summary["recording"]}',
        '- DMP fit RMS (rad): ' + ', '.join(f'{a} {v:.4f}' for a, v in summary['dmp_fit_rms_rad'].items()),
        "- Mirror varieties fitted to the two hands' paths (RMS): "
        + ', '.join(f'{k} {v["rms_m"] * 1000:.1f} mm' for k, v in summary['symmetry'].items()),
        f'- Chosen: **{summary["chosen_variety"]}**'
        + (
            f' (normal {np.round(chosen.A[0], 4).tolist()}, offset {float(np.atleast_1d(chosen.b)[0]):.4f} m)'
            if chosen is not None and chosen.kind == 'plane'
            else ''
        ),
        '',
        '| run | backend | rollouts | reward of the mean: start → end |',
        '|---|---|---|---|',
    ]
    sim = summary['sim_episode']
    lines.append(
        f'| REPS + coordination + symmetry | sim | {sim["rollouts"]} | '
        f'{sim["initial_reward"]:+.4f} → {sim["final_reward"]:+.4f} |'
    )
    for reduction, res in summary['kinematic_comparison'].items():
        lines.append(
            f'| reduction {reduction} | kinematic | {res["rollouts"]} | '
            f'{res["initial_reward"]:+.4f} → {res["final_reward"]:+.4f} |'
        )
    lines += [
        '',
        f'Wall time: {summary["wall_time_s"]:.0f} s.',
        '',
        '![learning curves](learning_curves.png)',
        '',
        '![sim episode](learning_curve_sim.png)',
        '',
        '![symmetry](symmetry.png)',
        '',
        '![the demonstration](demonstration_frames.png)',
        '',
        '![the learned motion](learned_motion_frames.png)',
        '',
        '![the learned motion, joints](learned_motion_joints.png)',
        '',
    ]
    (out / 'summary.md').write_text('\n'.join(lines))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='wam-demo', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results'), help='results folder (default: results)')
    args = parser.parse_args(argv)
    try:
        return run(args.out.resolve())
    except (RuntimeError, TimeoutError, ValueError) as error:
        log(f'FAILED: {error}')
        return 1


if __name__ == '__main__':
    sys.exit(main())
