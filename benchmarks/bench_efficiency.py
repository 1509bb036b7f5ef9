"""Learning efficiency: rollouts to reach the docs/design.md §12 threshold, 10 seeds per method.

threshold (per seed) = demo reward + 0.9 x (best mean reward any method reached
in that seed's runs - demo reward); a method's count is the rollouts done when
its reward of the mean first reaches it (not reached within the budget: null
in the JSON, +inf in the medians). Every method of a task gets the same
rollouts per update and updates (the task defaults of config/tasks.yaml).

- via_point: REPS, REPS + coordination (r = 2, Sigma_f defaults), WMLPS, and
  CMA-ES (`cma` package) on the same full-weight parametrization, population
  75, sigma = sqrt(sigma0^2), x0 = the demo weights.
  Targets: REPS+coordination < REPS and < CMA-ES.
- midpoint_via_points, both arms learning (14 DOF): REPS vs REPS +
  coordination, r = 2, 3, 4. Target: coordination (r <= 4) <= 0.5 x REPS.
- midpoint_via_points_multiprofile (no design target): the same 14-DOF comparison
  (r = 3, 4) on a demonstration whose joints move on different smooth profiles
  (staggered windows and excursions, as a recorded lift would), the via-points
  moved with it (the same offsets from the demo midpoint). Checks whether the
  min-jerk demo's rank-1 forcing is what holds coordination back.
- symmetric_via_points: no reduction, coordination (r = 4 of 14 DOF), symmetric
  learning (leader r = 2). Target: symmetry <= 0.6 x no reduction.

Writes benchmarks/results/efficiency.json and one PNG of the median learning
curves per task in benchmarks/results/.
"""

from __future__ import annotations

import os

# The learner's matrices are tiny; single-threaded BLAS avoids thread thrashing on shared cores.
for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import json  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
try:
    from wam_dmp_node.core.learning import Episode, EpisodeConfig, UpdateRecord
except ImportError:  # plain checkout without the workspace overlay
    sys.path.insert(0, str(ROOT / 'src' / 'wam_dmp_node'))
    from wam_dmp_node.core.learning import Episode, EpisodeConfig, UpdateRecord
from wam_dmp_node.core.learning.tasks import ARMS, Task, get_task  # noqa: E402
from wam_dmp_node.core.plots.curves import median_curve, plot_learning_curves, rollouts_to_threshold, threshold  # noqa: E402

RESULTS_DIR = ROOT / 'benchmarks' / 'results'
RESULTS = RESULTS_DIR / 'efficiency.json'
BOTH = {'learners': ['left', 'right']}
# Per-joint windows (fractions of the motion time) and excursions (rad) of the
# multi-profile lift: shoulder and elbow lead, the wrist follows, three joints
# overshoot and return.
MULTI_PROFILE = {
    'windows': [[0.2, 0.9], [0.0, 0.7], [0.3, 1.0], [0.05, 0.8], [0.4, 1.0], [0.25, 0.85], [0.5, 1.0]],
    'bumps': [0.0, -0.1, 0.1, 0.15, 0.0, -0.1, 0.0],
}


def _midpoints(task: Task) -> np.ndarray:
    """Midpoint of the two demo flanges at the task's via steps, (n, 3)."""
    demos = task.demonstrations()
    return 0.5 * sum(task.flange(a, demos[a].positions[task.via_steps]) for a in ARMS)


def multi_profile_params() -> dict:
    """task_params of midpoint_via_points with the multi-profile demo and the via-points moved along."""
    base = get_task('midpoint_via_points')
    demo = {**base.params['demo'], **MULTI_PROFILE}
    offsets = base.via_points - _midpoints(base)
    moved = _midpoints(get_task('midpoint_via_points', demo=demo)) + offsets
    return {**BOTH, 'demo': demo, 'via_points': moved.tolist()}


MULTI = multi_profile_params()

SUITES = {
    'via_point': {
        'reps': dict(task='via_point'),
        'reps+coordination(r=2)': dict(task='via_point', reduction='coordination', latent_dims=2),
        'wmlps': dict(task='via_point', algorithm='wmlps'),
        'cma-es': 'cma',
    },
    'midpoint_via_points': {
        'reps': dict(task='midpoint_via_points', task_params=BOTH),
        'reps+coordination(r=2)': dict(
            task='midpoint_via_points', task_params=BOTH, reduction='coordination', latent_dims=2
        ),
        'reps+coordination(r=3)': dict(
            task='midpoint_via_points', task_params=BOTH, reduction='coordination', latent_dims=3
        ),
        'reps+coordination(r=4)': dict(
            task='midpoint_via_points', task_params=BOTH, reduction='coordination', latent_dims=4
        ),
    },
    'midpoint_via_points_multiprofile': {
        'reps': dict(task='midpoint_via_points', task_params=MULTI),
        'reps+coordination(r=3)': dict(
            task='midpoint_via_points', task_params=MULTI, reduction='coordination', latent_dims=3
        ),
        'reps+coordination(r=4)': dict(
            task='midpoint_via_points', task_params=MULTI, reduction='coordination', latent_dims=4
        ),
    },
    'symmetric_via_points': {
        'none': dict(task='symmetric_via_points'),
        'coordination(r=4)': dict(task='symmetric_via_points', reduction='coordination', latent_dims=4),
        'symmetry(r=2)': dict(task='symmetric_via_points', reduction='symmetry', latent_dims=2),
    },
}


def run_cma(seed: int) -> tuple[list[UpdateRecord], float]:
    """CMA-ES on via_point's full DMP weights: population 75, sigma = sqrt(sigma0^2), 100 generations."""
    import cma

    ep = Episode(EpisodeConfig(task='via_point', num_updates=1, seed=seed))  # the same model, task and demo
    cfg = ep.config
    es = cma.CMAEvolutionStrategy(
        ep.model.theta0,
        float(np.sqrt(cfg.sigma0_sq)),
        {
            'popsize': cfg.rollouts_per_update,
            'seed': seed + 1,
            'verbose': -9,
            'CMA_diagonal': False,
            'tolfun': 0,
            'tolx': 0,
            'tolstagnation': 10**9,
            'tolfunhist': 0,
            'tolflatfitness': 10**9,
        },
    )
    records, start = [], time.perf_counter()
    n = cfg.rollouts_per_update
    for update in range(1, ep.task.defaults.num_updates + 1):
        x = np.asarray(es.ask())
        rewards = ep.task.reward({'left': ep.model.integrate(x)})
        es.tell(list(x), list(-rewards))
        mean_reward = float(ep.task.reward({'left': ep.model.integrate(np.asarray(es.mean)[None])})[0])
        records.append(
            UpdateRecord(
                update,
                update * n,
                mean_reward,
                float(rewards.mean()),
                float(rewards.std()),
                float(rewards.max()),
                float('nan'),
                float('nan'),
                float('nan'),
                False,
                n,
                time.perf_counter() - start,
            )
        )
    return records, ep.demo_reward


def run_method(spec, seed: int) -> tuple[list[UpdateRecord], float]:
    if spec == 'cma':
        return run_cma(seed)
    episode = Episode(EpisodeConfig(seed=seed, **spec))
    episode.run()
    return episode.records, episode.demo_reward


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _stats(values: list[float]) -> dict:
    """Median and spread of rollouts to threshold; unreached seeds are +inf (JSON null)."""
    arr = np.asarray(values, dtype=float)
    # 'nearest' quantiles pick sample values, so an unreached (+inf) seed never enters arithmetic.
    q25, q50, q75 = (np.percentile(arr, q, method='nearest') for q in (25, 50, 75))
    return {
        'per_seed': [_finite_or_none(v) for v in arr],
        'reached': int(np.isfinite(arr).sum()),
        'median': _finite_or_none(np.median(arr)) if np.isfinite(arr).sum() * 2 > arr.size else None,
        'q25': _finite_or_none(q25),
        'q50_nearest': _finite_or_none(q50),
        'q75': _finite_or_none(q75),
        'min': _finite_or_none(arr.min()),
        'max': _finite_or_none(arr.max()),
    }


def run_suite(task: str, methods: dict, seeds: range) -> dict:
    runs = {m: [] for m in methods}
    demo = None
    start = time.perf_counter()
    for seed in seeds:
        for name, spec in methods.items():
            records, demo_reward = run_method(spec, seed)
            runs[name].append(records)
            demo = demo_reward
    hits = {m: [] for m in methods}
    thresholds = []
    for i, _seed in enumerate(seeds):
        best = max(max(r.mean_reward for r in runs[m][i]) for m in methods)
        thr = threshold(demo, best)
        thresholds.append(thr)
        for m in methods:
            hits[m].append(rollouts_to_threshold(runs[m][i], thr))
    budget = runs[next(iter(methods))][0][-1].rollouts
    out = {
        'demo_reward': demo,
        'budget_rollouts': budget,
        'thresholds': thresholds,
        'wall_s': time.perf_counter() - start,
        'methods': {
            m: {
                'rollouts_to_threshold': _stats(hits[m]),
                'final_reward_median': float(np.median([r[-1].mean_reward for r in runs[m]])),
                'final_reward_iqr': [float(np.percentile([r[-1].mean_reward for r in runs[m]], q)) for q in (25, 75)],
            }
            for m in methods
        },
    }
    png = plot_learning_curves(
        {m: median_curve(runs[m]) for m in methods},
        RESULTS_DIR / f'efficiency_{task}.png',
        title=f'{task}: median over {len(seeds)} seeds',
        reference={'demonstration': demo, 'threshold (median)': float(np.median(thresholds))},
    )
    out['png'] = str(png.relative_to(ROOT))
    return out


def _median_hits(suite: dict, method: str) -> float:
    """Median rollouts to threshold, a method that never reached it counted at the budget (a lower bound)."""
    values = [
        v if v is not None else suite['budget_rollouts']
        for v in suite['methods'][method]['rollouts_to_threshold']['per_seed']
    ]
    return float(np.median(values))


def targets(results: dict) -> dict:
    """docs/design.md §12 target checks as ratios of median rollouts to threshold."""
    out = {}
    via = results.get('via_point')
    if via:
        c, r, e = (_median_hits(via, m) for m in ('reps+coordination(r=2)', 'reps', 'cma-es'))
        out['via_point: coordination / reps'] = {'ratio': c / r, 'target': '< 1', 'met': c < r}
        out['via_point: coordination / cma-es'] = {'ratio': c / e, 'target': '< 1', 'met': c < e}
    for task, note in (
        ('midpoint_via_points', None),
        ('midpoint_via_points_multiprofile', 'no design target: the demonstration check'),
    ):
        mid = results.get(task)
        if not mid:
            continue
        r = _median_hits(mid, 'reps')
        best = min(
            (m for m in mid['methods'] if m.startswith('reps+')),
            key=lambda m: (_median_hits(mid, m), -mid['methods'][m]['rollouts_to_threshold']['reached']),
        )
        ratio = _median_hits(mid, best) / r
        entry = {'ratio': ratio, 'target': '<= 0.5', 'met': ratio <= 0.5}
        out[f'{task}: {best} / reps'] = entry if note is None else {**entry, 'note': note}
    sym = results.get('symmetric_via_points')
    if sym:
        ratio = _median_hits(sym, 'symmetry(r=2)') / _median_hits(sym, 'none')
        out['symmetric_via_points: symmetry / none'] = {
            'ratio': ratio,
            'target': '<= 0.6',
            'met': ratio <= 0.6,
            'note': 'none counted at its budget when not reached',
        }
    return out


def run(num_seeds: int = 10, tasks: tuple[str, ...] = tuple(SUITES)) -> dict:
    """Every suite over `num_seeds` seeds; returns the figures (also the target checks)."""
    results = {task: run_suite(task, SUITES[task], range(num_seeds)) for task in tasks}
    results['targets'] = targets(results)
    results['seeds'] = num_seeds
    return results


def main() -> int:
    results = run()
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2))
    for task in SUITES:
        suite = results[task]
        print(
            f'{task}: demo reward {suite["demo_reward"]:+.4f}, budget {suite["budget_rollouts"]} rollouts, '
            f'{suite["wall_s"]:.0f} s'
        )
        for m, info in suite['methods'].items():
            s = info['rollouts_to_threshold']
            med = 'not reached' if s['median'] is None else f'{s["median"]:.0f}'
            print(
                f'  {m:<26} rollouts to threshold median {med:>11} (IQR {s["q25"]}-{s["q75"]}, '
                f'reached {s["reached"]}/{results["seeds"]}), final reward median {info["final_reward_median"]:+.4f}'
            )
    for name, t in results['targets'].items():
        print(f'{name}: {t["ratio"]:.2f} (target {t["target"]}) {"MET" if t["met"] else "NOT MET"}')
    print(f'-> {RESULTS}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
