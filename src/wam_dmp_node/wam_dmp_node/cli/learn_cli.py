r"""`wam-learn`: run learning episodes without ROS and write learning curves (docs/design.md §5–8, 13).

Every combination of the given --algorithm and --reduction values is one
method; each writes a CSV of its update records, and all of them share one
thesis-style PNG and a summary JSON.

    wam-learn --task via_point --algorithm reps wmlps --reduction none coordination \
        --latent-dims 2 --seed 1 --updates 100 --out results/learn
"""

from __future__ import annotations

import os

# The learner's matrices are tiny: multi-threaded BLAS only thrashes (benchmarks/bench_episode.py).
# Effective when this module is the entry point, i.e. before numpy is first imported.
for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Sequence, TextIO  # noqa: E402

from wam_cell_description import driver_interface as driver  # noqa: E402
from wam_dmp_node.core.files.checkpoints import load_checkpoint, save_checkpoint  # noqa: E402
from wam_dmp_node.core.files.demo_sources import load_demonstrations  # noqa: E402
from wam_dmp_node.core.learning.episode import Episode  # noqa: E402
from wam_dmp_node.core.learning.episode_config import ALGORITHMS, REDUCTIONS, REGIMES, EpisodeConfig, UpdateRecord  # noqa: E402
from wam_dmp_node.core.learning.tasks import TASKS, get_task  # noqa: E402
from wam_dmp_node.core.plots.curves import plot_learning_curves, write_csv  # noqa: E402


class ProgressBar:
    """Carriage-return progress line on a text stream (stderr)."""

    def __init__(self, label: str, total: int, stream: TextIO = sys.stderr, width: int = 30) -> None:
        self.label, self.total, self.stream, self.width = label, max(total, 1), stream, width

    def __call__(self, record: UpdateRecord) -> None:
        filled = int(self.width * min(record.update, self.total) / self.total)
        warn = ' eta@bound' if record.eta_at_bound else ''
        self.stream.write(
            f'\r{self.label:<28} [{"#" * filled}{"." * (self.width - filled)}] '
            f'{record.update}/{self.total} R(mu)={record.mean_reward:+.4f} '
            f'best={record.sample_best:+.4f} eta={record.eta:.3g} {record.elapsed:5.1f}s{warn}'
        )
        if record.update >= self.total:
            self.stream.write('\n')
        self.stream.flush()


def _slug(method: str) -> str:
    """File-name form of a method label: 'reps+coordination(r=2)' -> 'reps_coordination_r2'."""
    return method.replace('+', '_').replace('(', '_').replace(')', '').replace('=', '')


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='wam-learn', description=__doc__.split('\n\n')[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    p.add_argument('--task', default='via_point', choices=sorted(TASKS))
    p.add_argument('--algorithm', nargs='+', default=['reps'], choices=ALGORITHMS)
    p.add_argument('--reduction', nargs='+', default=['none'], choices=REDUCTIONS)
    p.add_argument('--regime', default='thesis', choices=REGIMES, help="defaults: the thesis's, or a robot's budget")
    p.add_argument('--latent-dims', type=int, default=0, help='r (0: task default per reduction)')
    p.add_argument(
        '--explained-variance', type=float, default=None, help="> 0: adaptive coordination (default: the regime's)"
    )
    p.add_argument('--updates', type=int, default=0, help='policy updates (0: task default)')
    p.add_argument('--rollouts', type=int, default=0, help='rollouts per update (0: task default)')
    p.add_argument('--epsilon', type=float, default=0.0, help='REPS KL bound (0: task default)')
    p.add_argument('--sigma0-sq', type=float, default=0.0, help='initial variance (0: task default)')
    p.add_argument('--sigma-f-sq', type=float, default=None, help="Sigma_f exploration (default: task's)")
    p.add_argument('--sigma-f-decay', type=float, default=None, help='Sigma_f decay per update')
    p.add_argument('--center-forcing', action='store_true', default=None, help='centre F before the SVD (44)')
    p.add_argument(
        '--learners', nargs='+', choices=('left', 'right'), default=None, help='midpoint_via_points: arms that learn'
    )
    p.add_argument('--leader', choices=('left', 'right'), default='left', help='symmetry: the learned arm')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--demo', default='', help='MCAP recording with /<arm>/wam/joint_states (default: task demo)')
    p.add_argument('--demo-dt', type=float, default=0.01, help='resampling step of --demo, s')
    p.add_argument('--resume', default='', help='checkpoint (.npz) to continue; other method options ignored')
    p.add_argument('--x-axis', choices=('rollouts', 'updates'), default='rollouts')
    p.add_argument('--out', default='results/learn', help='output folder')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def _run(episode: Episode, quiet: bool, checkpoint: Path) -> list[UpdateRecord]:
    bar = None if quiet else ProgressBar(episode.config.method, episode.config.num_updates)

    def progress(record: UpdateRecord) -> None:
        if episode.resumable:
            save_checkpoint(episode, checkpoint)
        if bar is not None:
            bar(record)

    return episode.run(progress=progress)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        if args.resume:
            episodes = [load_checkpoint(args.resume)]
        else:
            task_params = {'learners': args.learners} if args.learners else {}
            task = get_task(args.task, **task_params)
            topics = {arm: driver.topic(arm, driver.JOINT_STATES) for arm in task.arms}
            demos = load_demonstrations(args.demo, topics, args.demo_dt) if args.demo else None
            episodes = []
            for algorithm, reduction in itertools.product(args.algorithm, args.reduction):
                config = EpisodeConfig(
                    task=args.task,
                    algorithm=algorithm,
                    reduction=reduction,
                    latent_dims=args.latent_dims if reduction != 'none' else 0,
                    num_updates=args.updates,
                    rollouts_per_update=args.rollouts,
                    epsilon=args.epsilon,
                    sigma0_sq=args.sigma0_sq,
                    sigma_f_sq=args.sigma_f_sq,
                    sigma_f_decay=args.sigma_f_decay,
                    center_forcing=args.center_forcing,
                    leader=args.leader,
                    seed=args.seed,
                    regime=args.regime,
                    explained_variance=args.explained_variance,
                    task_params=task_params,
                )
                episodes.append(Episode(config, demonstrations=demos))
    except (ValueError, FileNotFoundError) as exc:
        print(f'wam-learn: error: {exc}', file=sys.stderr)
        return 2
    task_name = episodes[0].config.task
    seed = episodes[0].config.seed
    curves, summary = {}, {'task': task_name, 'seed': seed, 'methods': {}}
    start = time.perf_counter()
    for episode in episodes:
        method = episode.config.method
        stem = f'{task_name}_{_slug(method)}_seed{seed}'
        records = _run(episode, args.quiet, out / f'{stem}.ckpt.npz')
        curves[method] = records
        csv_path = write_csv(records, out / f'{stem}.csv')
        summary['methods'][method] = {
            'config': episode.config.to_dict(),
            'csv': str(csv_path),
            'demo_reward': episode.demo_reward,
            'initial_reward': episode.initial_reward,
            'final_reward': records[-1].mean_reward if records else None,
            'rollouts': records[-1].rollouts if records else 0,
            'elapsed_s': records[-1].elapsed if records else 0.0,
        }
    png = plot_learning_curves(
        curves,
        out / f'{task_name}_seed{seed}.png',
        title=f'{task_name}: reward of the mean (seed {seed})',
        x_axis=args.x_axis,
        reference={'demonstration': episodes[0].demo_reward},
    )
    summary['png'] = str(png)
    summary['wall_s'] = time.perf_counter() - start
    (out / f'{task_name}_seed{seed}.json').write_text(json.dumps(summary, indent=2))
    for method, info in summary['methods'].items():
        print(
            f'{method}: final reward of the mean {info["final_reward"]:+.4f} after {info["rollouts"]} rollouts '
            f'(demo {info["demo_reward"]:+.4f}) -> {info["csv"]}'
        )
    print(f'plot: {png}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
