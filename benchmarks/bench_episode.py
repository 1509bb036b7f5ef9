"""Thesis-size learning episode wall time (docs/design.md §12, second row).

100 updates x 75 rollouts of via_point (d = 7, N_f = 10, Nt = 100) on the
kinematic backend, REPS with and without the coordination matrix: the whole
`Episode` from construction (DMP fit, initial evaluation) to the last update,
best of 3 runs (time.perf_counter). Target: < 1 s.

The matrices are tiny (at most 140 x 140), so multi-threaded BLAS only adds
synchronisation; on this shared 2-core machine it is several times slower
when other processes load the cores. `main` therefore measures in two child
processes, BLAS at its default thread count and at OPENBLAS_NUM_THREADS=1
(what `wam-learn` and the benchmarks use), and reports both.
Writes benchmarks/results/episode.json.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
try:
    from wam_dmp_node.core.learning import Episode, EpisodeConfig
except ImportError:  # plain checkout without the workspace overlay
    sys.path.insert(0, str(ROOT / 'src' / 'wam_dmp_node'))
    from wam_dmp_node.core.learning import Episode, EpisodeConfig

TARGET_S = 1.0
RESULTS = ROOT / 'benchmarks' / 'results' / 'episode.json'
METHODS = {'reps': dict(reduction='none'), 'reps+coordination(r=2)': dict(reduction='coordination', latent_dims=2)}


def episode_time(seed: int, **kwargs) -> tuple[float, int, float]:
    """Wall seconds of one full episode, its rollout count and final reward of the mean."""
    start = time.perf_counter()
    episode = Episode(EpisodeConfig(task='via_point', num_updates=100, rollouts_per_update=75, seed=seed, **kwargs))
    episode.run()
    return time.perf_counter() - start, episode.records[-1].rollouts, episode.records[-1].mean_reward


def run(repeats: int = 3) -> dict:
    """Best-of-`repeats` wall time per method; returns the figures."""
    episode_time(0)  # warm-up: imports, BLAS initialisation
    out = {'target_s': TARGET_S, 'repeats': repeats, 'methods': {}}
    for name, kwargs in METHODS.items():
        times, finals = [], []
        for seed in range(repeats):
            wall, rollouts, final = episode_time(seed, **kwargs)
            times.append(wall)
            finals.append(final)
        out['methods'][name] = {
            'best_s': min(times),
            'times_s': times,
            'rollouts': rollouts,
            'final_rewards': finals,
            'ratio_to_target': min(times) / TARGET_S,
        }
    return out


def _child(threads: str | None) -> dict:
    env = dict(os.environ)
    for var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        env.pop(var, None)
        if threads is not None:
            env[var] = threads
    out = subprocess.run(
        [sys.executable, __file__, '--child'], env=env, check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out)


def main() -> int:
    if '--child' in sys.argv:
        print(json.dumps(run()))
        return 0
    result = {'blas_default_threads': _child(None), 'blas_single_thread': _child('1')}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2))
    ok = True
    for blas, figures in result.items():
        for name, m in figures['methods'].items():
            passed = m['best_s'] < TARGET_S
            ok &= passed or blas == 'blas_default_threads'
            print(
                f'{blas:<22} {name:<24} {m["rollouts"]} rollouts: best {m["best_s"]:.3f} s of '
                f'{len(m["times_s"])} (target < {TARGET_S:.1f} s, {m["ratio_to_target"]:.2f} of it) '
                f'{"PASS" if passed else "FAIL"}'
            )
    print(f'-> {RESULTS}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
