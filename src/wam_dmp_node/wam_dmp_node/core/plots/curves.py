"""Learning curves: CSV records and thesis-style plots (docs/design.md §5, 13).

The curve is the reward of the policy mean per update (the thesis's
`RmeanREPS` figures) with the +-2 sigma band of that update's sample rewards.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from wam_dmp_node.core.learning.episode_config import UpdateRecord

FIELDS = tuple(f.name for f in dataclasses.fields(UpdateRecord))


def write_csv(records: Iterable[UpdateRecord], path: str | Path) -> Path:
    """One row per update with every UpdateRecord field."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        for record in records:
            writer.writerow(record.to_dict())
    return path


def read_csv(path: str | Path) -> list[UpdateRecord]:
    """Records back from write_csv."""
    casts = {f.name: f.type for f in dataclasses.fields(UpdateRecord)}
    convert = {'int': int, 'float': float, 'bool': lambda s: s == 'True'}
    with open(path, newline='', encoding='utf-8') as fh:
        return [UpdateRecord(**{k: convert[casts[k]](v) for k, v in row.items()}) for row in csv.DictReader(fh)]


def rollouts_to_threshold(records: Sequence[UpdateRecord], threshold: float) -> float:
    """Rollouts done when the reward of the mean first reaches threshold (inf if never; docs/design.md §12)."""
    for record in records:
        if record.mean_reward >= threshold:
            return float(record.rollouts)
    return float('inf')


def threshold(demo_reward: float, best_reward: float, fraction: float = 0.9) -> float:
    """docs/design.md §12: demo reward + fraction x (best mean reward any method reached - demo reward)."""
    return demo_reward + fraction * (best_reward - demo_reward)


def median_curve(runs: Sequence[Sequence[UpdateRecord]]) -> list[UpdateRecord]:
    """Per-update median over seeds of every numeric field (runs of equal length), for plotting."""
    if not runs or len({len(r) for r in runs}) != 1:
        raise ValueError('need one or more runs of equal length')
    out = []
    for column in zip(*runs):
        values = {}
        for name in FIELDS:
            col = np.array([getattr(r, name) for r in column], dtype=float)
            values[name] = float(np.nanmedian(col)) if np.isfinite(col).any() else float('nan')
        values.update(
            update=column[0].update,
            rollouts=column[0].rollouts,
            num_valid=int(values['num_valid']),
            eta_at_bound=any(r.eta_at_bound for r in column),
        )
        out.append(UpdateRecord(**values))
    return out


def plot_learning_curves(
    curves: Mapping[str, Sequence[UpdateRecord]],
    path: str | Path,
    title: str = '',
    x_axis: str = 'rollouts',
    reference: Mapping[str, float] | None = None,
) -> Path:
    """PNG of the reward of the mean per update, one curve per method with its +-2 sigma sample band.

    x_axis: 'rollouts' or 'updates'. reference: horizontal lines (label -> reward),
    e.g. the demonstration's reward or a threshold.
    """
    if x_axis not in ('rollouts', 'updates'):
        raise ValueError(f"x_axis must be 'rollouts' or 'updates', got {x_axis!r}")
    if not curves or any(len(r) == 0 for r in curves.values()):
        raise ValueError('need at least one non-empty curve')
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 5), dpi=120)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    levels = [r.mean_reward for records in curves.values() for r in records] + list((reference or {}).values())
    levels = np.asarray(levels, dtype=float)
    levels = levels[np.isfinite(levels)]
    for i, (label, records) in enumerate(curves.items()):
        color = colors[i % len(colors)]
        x = np.array([r.rollouts if x_axis == 'rollouts' else r.update for r in records], dtype=float)
        mean = np.array([r.mean_reward for r in records])
        s_mean = np.array([r.sample_mean for r in records])
        s_std = np.array([r.sample_std for r in records])
        ax.fill_between(x, s_mean - 2 * s_std, s_mean + 2 * s_std, color=color, alpha=0.15, linewidth=0)
        ax.plot(x, mean, color=color, linewidth=2, label=f'{label} (final {mean[-1]:.4f})')
    for j, (label, value) in enumerate((reference or {}).items()):
        ax.axhline(value, color='0.4', linestyle=('--', ':', '-.')[j % 3], linewidth=1, label=f'{label} ({value:.4f})')
    if levels.size:
        # Early sample bands can be far wider than the curves; frame the curves and clip the bands.
        lo, hi = levels.min(), levels.max()
        pad = 0.15 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-3)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel('rollouts' if x_axis == 'rollouts' else 'policy updates')
    ax.set_ylabel("reward R(μ) of the policy mean\n(shaded: sample rewards' mean ± 2σ)")
    ax.set_title(title or 'Learning curves')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
