"""Learning efficiency on task families in the robot regime (docs/design.md §12.2).

Every method learns random variants of a task (`families.variant`) with the robot regime's budget:
K = 12 rollouts per update, 20 updates (240 rollouts), the previous update's rollouts re-used by
importance weights (not by CMA-ES, which keeps its own update). Each method's sigma0^2 (and PI^BB's
eliteness) is the best of one grid on the tuning variants only (``--tune``, which writes every
setting tried to benchmarks/results/families_tuning.json); the report runs variants 0-19 x 5 seeds.

Per variant the threshold is 90 % of the way from its demonstration's reward to the best reward of
the mean any method reached on it. Figures per method: rollouts to threshold (median, IQR; an
unreached run counts as +inf), the fraction of runs that reach it, and the progress of the mean,
(R - R_demo)/(R_best - R_demo), at 60, 120 and 240 rollouts. Targets (§12.2): REPS + adaptive
coordination <= 0.5 x plain REPS and below tuned PI^BB and CMA-ES on the via_point and midpoint
families; symmetric learning <= 0.5 x no reduction on the symmetric family.

Writes benchmarks/results/families.json and families_robot_regime.png (the median curves).
"""

from __future__ import annotations

import os

for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
try:
    from wam_dmp_node.core.learning import Episode, EpisodeConfig
except ImportError:  # plain checkout without the workspace overlay
    sys.path.insert(0, str(ROOT / 'src' / 'wam_dmp_node'))
    from wam_dmp_node.core.learning import Episode, EpisodeConfig
from wam_dmp_node.core.learning.families import REPORT_SEEDS, TUNING_SEEDS, variant  # noqa: E402

RESULTS_DIR = ROOT / 'benchmarks' / 'results'
RESULTS = RESULTS_DIR / 'families.json'
TUNING = RESULTS_DIR / 'families_tuning.json'
SEEDS = range(5)
TUNING_VARIANTS = TUNING_SEEDS[:10]
SIGMA0_GRID = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0)
ELITENESS_GRID = (5.0, 10.0, 20.0)
BUDGET_POINTS = (60, 120, 240)

# The coordination families' methods: plain, with the coordination matrix (adaptive and the
# thesis's fixed r), and the tuned peers.
COORDINATION_METHODS = {
    'reps': dict(algorithm='reps'),
    'reps+coordination(adaptive)': dict(algorithm='reps', reduction='coordination'),
    'reps+coordination(thesis r)': dict(algorithm='reps', reduction='coordination', explained_variance=0.0),
    'pi-bb': dict(algorithm='pi-bb'),
    'pi-bb+coordination(adaptive)': dict(algorithm='pi-bb', reduction='coordination'),
    'cma-es': dict(algorithm='cma-es'),
}
# family -> method -> EpisodeConfig fields besides the variant's, the regime and sigma0^2.
METHODS = {
    # via_point also measures the re-use of the previous update's rollouts against none
    'via_point': {
        'reps': COORDINATION_METHODS['reps'],
        'reps (no re-use)': dict(algorithm='reps', reuse=False),
        **{m: f for m, f in COORDINATION_METHODS.items() if m != 'reps'},
    },
    'midpoint_via_points': dict(COORDINATION_METHODS),
    'symmetric_via_points': {
        'reps': dict(algorithm='reps'),
        'reps+symmetry(adaptive)': dict(algorithm='reps', reduction='symmetry'),
        'pi-bb': dict(algorithm='pi-bb'),
        'pi-bb+symmetry(adaptive)': dict(algorithm='pi-bb', reduction='symmetry'),
    },
}
# The thesis regime (the tasks' own K = 72-75 and 60-100 updates, no re-use, their tuned sigma0^2) on
# the coordination families, one seed per report variant: coordination <= 1.0 x REPS.
THESIS_METHODS = {
    'reps': dict(algorithm='reps'),
    'reps+coordination(adaptive)': dict(algorithm='reps', reduction='coordination', explained_variance=0.9),
    'reps+coordination(thesis r)': dict(algorithm='reps', reduction='coordination'),
}
THESIS_FAMILIES = ('via_point', 'midpoint_via_points')
THESIS_SEEDS = range(1)
TARGETS = {
    'via_point': ('reps+coordination(adaptive)', ('reps', 'pi-bb', 'cma-es')),
    'midpoint_via_points': ('reps+coordination(adaptive)', ('reps', 'pi-bb', 'cma-es')),
    'symmetric_via_points': ('reps+symmetry(adaptive)', ('reps',)),
}


def _grid(spec: dict) -> list[dict]:
    """The settings one method is tuned over: sigma0^2, and PI^BB's eliteness."""
    if spec['algorithm'] == 'pi-bb':
        return [dict(sigma0_sq=s, pibb_eliteness=h) for s in SIGMA0_GRID for h in ELITENESS_GRID]
    return [dict(sigma0_sq=s) for s in SIGMA0_GRID]


def run_one(job: tuple) -> dict:
    """One episode (robot regime unless ``fields`` say otherwise): the mean's reward per update, the demo's."""
    family, variant_seed, seed, fields = job
    v = variant(family, variant_seed)
    episode = Episode(EpisodeConfig(**v.config_fields(), **{'regime': 'robot', 'seed': seed, **fields}))
    episode.run()
    return {
        'rollouts': [0] + [r.rollouts for r in episode.records],
        'rewards': [episode.initial_reward] + [r.mean_reward for r in episode.records],
        'demo': episode.demo_reward,
    }


def _progress(run: dict, best: float) -> np.ndarray:
    """(R - R_demo)/(R_best - R_demo) of the mean after each update."""
    span = best - run['demo']
    return (np.asarray(run['rewards']) - run['demo']) / span if span > 0 else np.zeros(len(run['rewards']))


def _summary(
    runs: dict[str, list[dict]], keys: list[tuple[int, int]], budget_points: tuple[int, ...] = BUDGET_POINTS
) -> dict:
    """Per method: rollouts to threshold, fraction reached, progress at the budget points."""
    best = {key: max(np.nanmax(runs[m][i]['rewards']) for m in runs) for i, key in enumerate(keys)}
    out = {}
    for method, method_runs in runs.items():
        hits, at = [], {b: [] for b in budget_points}
        for key, run in zip(keys, method_runs):
            progress = _progress(run, best[key])
            reached = np.flatnonzero(progress >= 0.9)
            hits.append(float(run['rollouts'][reached[0]]) if reached.size else float('inf'))
            for b in budget_points:
                index = int(np.searchsorted(run['rollouts'], b))
                at[b].append(float(progress[min(index, len(progress) - 1)]))
        arr = np.asarray(hits)
        q25, q50, q75 = (np.percentile(arr, q, method='nearest') for q in (25, 50, 75))
        budget = method_runs[0]['rollouts'][-1]
        out[method] = {
            'rollouts_to_threshold': {
                # unreached runs counted one update past the budget: a lower bound of the median
                'median_bounded': float(
                    np.median(np.where(np.isfinite(arr), arr, budget + method_runs[0]['rollouts'][1]))
                ),
                'median': float(q50) if np.isfinite(q50) else None,
                'q25': float(q25) if np.isfinite(q25) else None,
                'q75': float(q75) if np.isfinite(q75) else None,
                'reached_fraction': float(np.isfinite(arr).mean()),
            },
            'progress': {
                str(b): {
                    'median': float(np.median(v)),
                    'q25': float(np.percentile(v, 25)),
                    'q75': float(np.percentile(v, 75)),
                }
                for b, v in at.items()
            },
            'median_progress_curve': np.median([_progress(r, best[k]) for k, r in zip(keys, method_runs)], 0).tolist(),
        }
    return out


def _run_all(jobs: list[tuple], processes: int) -> list[dict]:
    if processes <= 1:
        return [run_one(j) for j in jobs]
    with multiprocessing.get_context('spawn').Pool(processes) as pool:
        return pool.map(run_one, jobs, chunksize=4)


def tune(processes: int) -> dict:
    """Every grid setting of every method on the tuning variants; the best by median progress at 240."""
    log, chosen = {}, {}
    for family, methods in METHODS.items():
        settings = [(m, s) for m, spec in methods.items() for s in _grid(spec)]
        keys = [(v, seed) for v in TUNING_VARIANTS for seed in range(1)]
        jobs = [(family, v, seed, {**methods[m], **s}) for m, s in settings for v, seed in keys]
        started = time.perf_counter()
        results = _run_all(jobs, processes)
        runs = {
            f'{m} {json.dumps(s)}': results[i * len(keys) : (i + 1) * len(keys)] for i, (m, s) in enumerate(settings)
        }
        summary = _summary(runs, keys)
        log[family] = {name: {'progress_240_median': summary[name]['progress']['240']['median']} for name in summary}
        chosen[family] = {}
        for method in methods:
            candidates = [(m, s) for m, s in settings if m == method]
            best = max(candidates, key=lambda ms: summary[f'{ms[0]} {json.dumps(ms[1])}']['progress']['240']['median'])
            chosen[family][method] = best[1]
        print(f'tuned {family} in {time.perf_counter() - started:.0f} s: {json.dumps(chosen[family])}', flush=True)
    out = {'variants': list(TUNING_VARIANTS), 'seeds': [0], 'grid': log, 'chosen': chosen}
    TUNING.write_text(json.dumps(out, indent=2))
    return out


def report(processes: int, variants: range = REPORT_SEEDS, seeds: range = SEEDS) -> dict:
    """Every method, tuned, on the report variants; medians, IQRs, targets, plots."""
    chosen = json.loads(TUNING.read_text())['chosen']
    results = {'variants': list(variants), 'seeds': list(seeds), 'families': {}, 'targets': {}}
    for family, methods in METHODS.items():
        keys = [(v, s) for v in variants for s in seeds]
        jobs = [(family, v, s, {**spec, **chosen[family][m]}) for m, spec in methods.items() for v, s in keys]
        started = time.perf_counter()
        flat = _run_all(jobs, processes)
        runs = {m: flat[i * len(keys) : (i + 1) * len(keys)] for i, m in enumerate(methods)}
        summary = _summary(runs, keys)
        results['families'][family] = {'wall_s': time.perf_counter() - started, 'settings': chosen[family], **summary}
        ours, peers = TARGETS[family]
        for peer in peers:
            bound = 0.5 if peer == 'reps' else 1.0
            results['targets'][f'{family}: {ours} / {peer}'] = _target(summary, ours, peer, bound, peer != 'reps')
        print(f'{family}: {time.perf_counter() - started:.0f} s', flush=True)
    _plot(results['families'])
    results['thesis'] = thesis_report(processes, variants)
    for family, summary in results['thesis'].items():
        for ours in ('reps+coordination(thesis r)', 'reps+coordination(adaptive)'):
            results['targets'][f'thesis regime, {family}: {ours} / reps'] = _target(summary, ours, 'reps', 1.0, False)
    RESULTS.write_text(json.dumps(results, indent=2))
    return results


def _target(summary: dict, ours: str, peer: str, bound: float, strict: bool) -> dict:
    """Ratio of median rollouts to threshold (unreached runs one update past the budget), against a bound."""
    mine = summary[ours]['rollouts_to_threshold']['median_bounded']
    theirs = summary[peer]['rollouts_to_threshold']['median_bounded']
    ratio = mine / theirs
    return {
        'ratio': ratio,
        'target': f'< {bound:g}' if strict else f'<= {bound:g}',
        'met': bool(ratio < bound if strict else ratio <= bound),
        'note': 'unreached runs counted one update past the budget',
    }


def thesis_report(processes: int, variants: range) -> dict:
    """THESIS_METHODS on THESIS_FAMILIES in the thesis regime, one seed per report variant."""
    out = {}
    for family in THESIS_FAMILIES:
        keys = [(v, s) for v in variants for s in THESIS_SEEDS]
        fields = {m: {**spec, 'regime': 'thesis'} for m, spec in THESIS_METHODS.items()}
        jobs = [(family, v, s, fields[m]) for m in THESIS_METHODS for v, s in keys]
        started = time.perf_counter()
        flat = _run_all(jobs, processes)
        runs = {m: flat[i * len(keys) : (i + 1) * len(keys)] for i, m in enumerate(THESIS_METHODS)}
        budget = runs['reps'][0]['rollouts'][-1]
        out[family] = {
            'wall_s': time.perf_counter() - started,
            **_summary(runs, keys, (budget // 4, budget // 2, budget)),
        }
        print(f'thesis regime, {family}: {time.perf_counter() - started:.0f} s', flush=True)
    return out


# One colour per method on every panel.
COLOURS = {name: f'C{i}' for i, name in enumerate(dict.fromkeys(m for methods in METHODS.values() for m in methods))}


def _curves(ax, family: str, summary: dict) -> None:
    """Median progress of the mean against rollouts, one line per method."""
    for method, info in summary.items():
        if isinstance(info, dict) and 'median_progress_curve' in info:
            curve = info['median_progress_curve']
            ax.plot(np.arange(len(curve)) * 12, curve, label=method, color=COLOURS[method])
    ax.axhline(0.9, color='grey', linestyle='--', linewidth=0.8, label='threshold (0.9)')
    ax.set_xlabel('rollouts')
    ax.set_ylabel('progress of the mean (0 demo, 1 best)')
    ax.set_title(family)
    ax.set_ylim(-0.1, 1.05)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _plot(families: dict) -> None:
    """families_robot_regime.png: the median curves of every method on every family, side by side."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(families), figsize=(5.2 * len(families), 4.6))
    for ax, (family, summary) in zip(np.atleast_1d(axes), families.items()):
        _curves(ax, family, summary)
    fig.suptitle(
        f'Robot regime (12 rollouts x 20 updates): median over report variants '
        f'{REPORT_SEEDS[0]}-{REPORT_SEEDS[-1]} x {len(SEEDS)} seeds'
    )
    fig.tight_layout()
    fig.savefig(RESULTS_DIR / 'families_robot_regime.png', dpi=100)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--tune', action='store_true', help='run the tuning grid first (writes the tuning log)')
    parser.add_argument('--processes', type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    if args.tune or not TUNING.exists():
        tune(args.processes)
    results = report(args.processes)
    for family, summary in results['families'].items():
        print(f'{family} ({summary["wall_s"]:.0f} s):')
        for method, info in summary.items():
            if not isinstance(info, dict) or 'rollouts_to_threshold' not in info:
                continue
            r, p = info['rollouts_to_threshold'], info['progress']
            print(
                f'  {method:<30} rollouts to threshold median {r["median"]} (IQR {r["q25"]}-{r["q75"]}, '
                f'reached {r["reached_fraction"]:.0%}); progress at 60/120/240: '
                f'{p["60"]["median"]:.2f} / {p["120"]["median"]:.2f} / {p["240"]["median"]:.2f}'
            )
    for family, summary in results['thesis'].items():
        print(f'thesis regime, {family} ({summary["wall_s"]:.0f} s):')
        for method, info in summary.items():
            if isinstance(info, dict) and 'rollouts_to_threshold' in info:
                r = info['rollouts_to_threshold']
                print(
                    f'  {method:<30} rollouts to threshold median {r["median"]} (reached {r["reached_fraction"]:.0%})'
                )
    for name, t in results['targets'].items():
        print(f'{name}: {t["ratio"]:.2f} (target {t["target"]}) {"MET" if t["met"] else "NOT MET"}')
    print(f'-> {RESULTS}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
