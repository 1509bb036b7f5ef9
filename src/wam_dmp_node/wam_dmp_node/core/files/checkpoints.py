"""Episode checkpoints: `Episode.state_dict()` as one .npz (arrays exact, the rest as JSON), written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wam_dmp_node.core.learning.episode import BATCH_FIELDS, Episode

DEMO_KEYS = ('t', 'positions', 'velocities', 'accelerations')
META_KEYS = ('version', 'config', 'rng', 'records', 'elapsed', 'initial_reward')


def save_checkpoint(episode: Episode, path: str | Path) -> Path:
    """Write the episode's state to ``path`` (a temporary file renamed into place: never half a checkpoint)."""
    path = Path(path)
    state = episode.state_dict()
    arrays = {'mean': state['mean'], 'cov': state['cov']}
    for key in ('omega', 'anchor'):
        if state[key] is not None:
            arrays[key] = state[key]
    for key in ('batch', 'previous'):
        if state[key] is not None:
            arrays.update({f'{key}/{field}': state[key][field] for field in BATCH_FIELDS})
    for arm, demo in state['demonstrations'].items():
        for key in DEMO_KEYS:
            arrays[f'demo/{arm}/{key}'] = demo[key]
    meta = {k: state[k] for k in META_KEYS}
    meta['joint_names'] = {a: d['joint_names'] for a, d in state['demonstrations'].items()}
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'wb') as fh:
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
    tmp.replace(path)
    return path


def load_checkpoint(path: str | Path) -> Episode:
    """Resume an episode from `save_checkpoint`: it continues bit-identically."""
    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(str(data['meta']))
        demos = {
            arm: {key: data[f'demo/{arm}/{key}'] for key in DEMO_KEYS} | {'joint_names': names}
            for arm, names in meta['joint_names'].items()
        }
        batches = {
            key: {field: data[f'{key}/{field}'] for field in BATCH_FIELDS}
            if all(f'{key}/{field}' in data.files for field in BATCH_FIELDS)
            else None
            for key in ('batch', 'previous')
        }
        state = {
            **{k: meta.get(k) for k in META_KEYS},
            'demonstrations': demos,
            'mean': data['mean'],
            'cov': data['cov'],
            'omega': data['omega'] if 'omega' in data.files else None,
            'anchor': data['anchor'] if 'anchor' in data.files else None,
            **batches,
        }
    return Episode.from_state(state)
