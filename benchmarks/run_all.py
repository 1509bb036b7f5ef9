"""`make bench`: every benchmark of docs/design.md §12, each against its baseline in the same run.

Each benchmark runs as its own process (so one cannot slow or break another) and writes
its JSON to benchmarks/results/; this script then writes benchmarks/results/summary.json
and summary.md: the machine, versions, date, and one row per docs/design.md §12 target with the
measured figure, the baseline's figure and whether the target is met.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / 'results'
BENCHMARKS = [  # script, arguments
    ('bench_dmp_rollouts.py', []),
    ('bench_episode.py', []),
    ('bench_sim_rollouts.py', []),
    ('bench_joint_state_lateness.py', ['--seconds', '20']),
    ('bench_recorder.py', ['--duration', '60']),
    ('bench_efficiency.py', []),
    ('bench_families.py', []),
    ('bench_workers.py', []),
]


def machine() -> dict:
    cpu = next(
        (
            line.split(':', 1)[1].strip()
            for line in Path('/proc/cpuinfo').read_text().splitlines()
            if line.startswith('model name')
        ),
        platform.processor(),
    )
    versions = {
        name: metadata.version(name)
        for name in ('numpy', 'scipy', 'pybullet', 'mcap', 'cma', 'movement_primitives', 'ros-jazzy-rclpy')
    }
    return {
        'date': time.strftime('%Y-%m-%d %H:%M:%S %Z'),
        'cpu': cpu,
        'cores': os.cpu_count(),
        'python': platform.python_version(),
        'platform': platform.platform(),
        'versions': versions,
    }


def load(name: str) -> dict:
    path = RESULTS / name
    return json.loads(path.read_text()) if path.exists() else {}


def rows() -> list[dict]:
    """docs/design.md §12 rows from the benchmarks' JSON files."""
    out = []
    dmp = load('dmp_rollouts.json')
    if dmp:
        out.append(
            dict(
                what='batch DMP rollouts (K=75, d=7, Nf=10, Nt=100)',
                target='≥ 50× faster',
                measured=f'{dmp["ours_integrate_ms"]:.2f} ms',
                baseline=f'movement_primitives {dmp["movement_primitives_ms"]:.0f} ms',
                ratio=f'{dmp["speedup"]:.0f}×',
                met=dmp['speedup'] >= 50,
            )
        )
    episode = load('episode.json')
    if episode:
        for setting, label in (('blas_single_thread', 'single-thread BLAS'), ('blas_default_threads', 'default BLAS')):
            methods = episode.get(setting, {}).get('methods', {})
            for method, figures in methods.items():
                seconds = figures.get('best_s', figures.get('seconds'))
                out.append(
                    dict(
                        what=f'thesis episode 100×75 via_point, {method}, {label}',
                        target='< 1 s',
                        measured=f'{seconds:.2f} s',
                        baseline='1 s target',
                        ratio=f'{seconds:.2f}',
                        met=seconds < 1.0,
                    )
                )
    sim = load('sim_rollouts.json')
    if sim:
        out.append(
            dict(
                what='sim fast rollouts, 75 × 1 s two-arm',
                target='≥ 0.8 of bare stepSimulation',
                measured=f'{sim["engine_physics_steps_per_s"]:.0f} steps/s',
                baseline=f'bare {sim["bare_physics_steps_per_s"]:.0f} steps/s',
                ratio=f'{sim["ratio"]:.2f}',
                met=sim['ratio'] >= 0.8,
            )
        )
    labels = {
        'idle': 'idle',
        'profile': 'sim profile load (rollouts, recorder, teacher)',
        'hogs': 'two CPU hogs',
        'flood': '1000 joint_trajectory commands a second',
    }
    for result in load('joint_state_lateness.json') or []:
        load_name = result['scenario'].removesuffix('_rt')
        figures = [result[a] for a in ('left', 'right')]
        priority = 'SCHED_FIFO' if result['realtime_priority'] else 'normal priority'
        measured = (
            f'p50 {max(f["lateness_p50_ms"] for f in figures):.2f} / p99 '
            f'{max(f["lateness_p99_ms"] for f in figures):.2f} / max '
            f'{max(f["lateness_max_ms"] for f in figures):.1f} ms, '
            f'{sum(f["missing_ticks"] for f in figures)} ticks missing, RTF '
            f'{min(f["real_time_factor"] for f in figures):.3f}'
        )
        if 'recorder_missing_ticks' in result:
            measured += f', recorder missing {sum(result["recorder_missing_ticks"].values())}'
        out.append(
            dict(
                what=f'joint_states lateness per arm, {labels[load_name]}, {priority}',
                target=result['target'],
                measured=measured,
                baseline='2 ms tick grid',
                ratio=f'{max(f["lateness_p99_ms"] for f in figures) / 2.0:.2f}',
                met=bool(result['met']),
            )
        )
    recorder = load('recorder.json')
    if recorder:
        lost = sum(recorder['lost'].values())
        out.append(
            dict(
                what=f'recorder, 2 × {recorder["rate_hz"]:.0f} Hz JointState for {recorder["duration_s"]:.0f} s',
                target='0 lost',
                measured=f'{lost} lost of {sum(recorder["published"].values())}',
                baseline=f'{recorder["recorder_cpu_percent_of_one_core"]:.0f} % of a core',
                ratio='-',
                met=lost == 0,
            )
        )
    efficiency = load('efficiency.json')
    for label, target in efficiency.get('targets', {}).items():
        task, _, methods = label.partition(': ')
        ours, _, peer = methods.partition(' / ')
        by_name = efficiency.get(task, {}).get('methods', {})
        out.append(
            dict(
                what=f'rollouts to threshold, {task}: {ours} vs {peer} (median of 10 seeds)',
                target=str(target.get('target')),
                measured=_median_rollouts(by_name, ours),
                baseline=_median_rollouts(by_name, peer),
                ratio=f'{target["ratio"]:.2f}',
                met=bool(target['met']),
            )
        )
    workers = load('workers.json').get('shared_memory')
    if workers:
        out.append(
            dict(
                what='rollout workers, 75 × 1 s two-arm, 2 vs 1',
                target='≥ 1.7×',
                measured=f'{workers["rollouts_per_s_2"]:.1f} rollouts/s',
                baseline=f'1 worker {workers["rollouts_per_s_1"]:.1f} rollouts/s',
                ratio=f'{workers["ratio"]:.2f}',
                met=workers['ratio'] >= 1.7,
            )
        )
    families = load('families.json')
    for label, target in families.get('targets', {}).items():
        family, _, methods = label.partition(': ')
        ours, _, peer = methods.partition(' / ')
        if family.startswith('thesis regime, '):
            family = family.removeprefix('thesis regime, ')
            by_name, regime, runs = families['thesis'][family], 'thesis regime', len(families['variants'])
        else:
            by_name, regime = families['families'][family], 'robot regime (12 x 20, re-use)'
            runs = len(families['variants']) * len(families['seeds'])
        out.append(
            dict(
                what=f'{regime}, {family} family: {ours} vs {peer}, rollouts to threshold (median of {runs} runs)',
                target=str(target['target']),
                measured=_family_figures(by_name[ours]),
                baseline=_family_figures(by_name[peer]),
                ratio='-' if target['ratio'] is None else f'{target["ratio"]:.2f}',
                met=bool(target['met']),
            )
        )
    return out


def _family_figures(method: dict) -> str:
    """'132 (reached 55 %; progress at 60/120/240: 0.71/0.84/0.90)' of one method on a family."""
    hits, progress = method['rollouts_to_threshold'], method['progress']
    median = 'not reached' if hits['median'] is None else f'{hits["median"]:.0f}'
    at = '/'.join(f'{v["median"]:.2f}' for v in progress.values())
    return f'{median} (reached {hits["reached_fraction"]:.0%}; progress at {"/".join(progress)}: {at})'


def _median_rollouts(methods: dict, short: str) -> str:
    """'1425 (10/10 reached)' for the method whose name matches the short label."""
    name = short if short in methods else next((n for n in methods if short in n), None)
    if name is None:
        return short
    figures = methods[name]['rollouts_to_threshold']
    median = figures['median']
    shown = 'not reached' if median is None else f'{median:.0f}'
    return f'{name}: {shown} ({figures["reached"]}/{len(figures["per_seed"])} reached)'


def families_table(families: dict) -> list[str]:
    """Every method on every family (docs/design.md §12.2): both regimes, medians and IQRs."""
    if not families:
        return []
    runs = len(families['variants']) * len(families['seeds'])
    lines = [
        '',
        f'Task families (report variants {families["variants"][0]}-{families["variants"][-1]}; robot regime '
        f'12 rollouts x 20 updates, {runs} runs per method; thesis regime one seed per variant). Rollouts to '
        'the threshold: median (IQR), unreached as ∞; progress of the mean: median (IQR) of '
        '(R - R_demo)/(R_best - R_demo) at 60, 120 and 240 rollouts '
        '(thesis regime: at 1/4, 1/2 and all of its budget).',
        '',
        '| regime | family | method | rollouts to threshold | reached | progress at 60 / 120 / 240 |',
        '|---|---|---|---|---|---|',
    ]
    for regime, by_family in (('robot', families['families']), ('thesis', families.get('thesis', {}))):
        for family, summary in by_family.items():
            for method, info in summary.items():
                if not isinstance(info, dict) or 'rollouts_to_threshold' not in info:
                    continue
                hits, progress = info['rollouts_to_threshold'], info['progress']
                shown = ['∞' if hits[k] is None else f'{hits[k]:.0f}' for k in ('median', 'q25', 'q75')]
                at = ' / '.join(f'{v["median"]:.2f} ({v["q25"]:.2f}-{v["q75"]:.2f})' for v in progress.values())
                lines.append(
                    f'| {regime} | {family} | {method} | {shown[0]} ({shown[1]}-{shown[2]}) | '
                    f'{hits["reached_fraction"]:.0%} | {at} |'
                )
    return lines


def markdown(info: dict, table: list[dict], timings: dict) -> str:
    lines = [
        '# Benchmark results',
        '',
        f'{info["date"]}, {info["cpu"]} ({info["cores"]} cores), Python {info["python"]}',
        '',
        'Versions: ' + ', '.join(f'{k} {v}' for k, v in info['versions'].items()),
        '',
        '| what | target | measured | baseline | ratio | met |',
        '|---|---|---|---|---|---|',
    ]
    for row in table:
        lines.append(
            f'| {row["what"]} | {row["target"]} | {row["measured"]} | {row["baseline"]} | '
            f'{row["ratio"]} | {"yes" if row["met"] else "**missed**"} |'
        )
    lines += families_table(load('families.json'))
    lines += ['', 'Wall time per benchmark: ' + ', '.join(f'{k} {v:.0f} s' for k, v in timings.items()), '']
    return '\n'.join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--only',
        nargs='+',
        metavar='SCRIPT',
        help="run these benchmarks only; the summary keeps the others' last results",
    )
    only = parser.parse_args().only
    unknown = set(only or ()) - {script for script, _ in BENCHMARKS}
    if unknown:
        parser.error(f'unknown benchmarks {sorted(unknown)}')
    RESULTS.mkdir(exist_ok=True)
    timings, failures = {}, []
    for script, args in BENCHMARKS:
        if only and script not in only:
            continue
        label = ' '.join([script, *args])
        print(f'== {label}', flush=True)
        start = time.monotonic()
        code = subprocess.call([sys.executable, str(HERE / script), *args], cwd=HERE.parent)
        timings[label] = time.monotonic() - start
        if code != 0:
            failures.append(f'{label} (exit {code})')
    if only:  # the other benchmarks' timings are those of their last run
        timings = {**load('summary.json').get('timings_s', {}), **timings}
    info, table = machine(), rows()
    (RESULTS / 'summary.json').write_text(
        json.dumps({'machine': info, 'rows': table, 'timings_s': timings, 'failures': failures}, indent=2)
    )
    (RESULTS / 'summary.md').write_text(markdown(info, table, timings))
    print(markdown(info, table, timings))
    if failures:
        print('benchmarks that failed: ' + ', '.join(failures), file=sys.stderr)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
