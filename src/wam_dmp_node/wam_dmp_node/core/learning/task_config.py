"""The task configuration (config/tasks.yaml, docs/design.md §8): where it is, its defaults, its values checked.

A task entry has a description, the arms it uses, learning defaults (the file's
``defaults`` section, overridden per task) and reward parameters (``params``).
"""

from __future__ import annotations

import dataclasses
import os
import typing
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from wam_cell_description.kinematics import ARMS

CONFIG_NAME = 'tasks.yaml'
PACKAGE = 'wam_dmp_node'


@dataclasses.dataclass(frozen=True)
class TaskDefaults:
    """Learning defaults of a task (config/tasks.yaml); zero request fields fall back to these."""

    num_updates: int
    rollouts_per_update: int
    epsilon: float
    sigma0_sq_full: float
    sigma0_sq_latent: float
    num_basis: int
    alpha_z: float
    beta_z: float
    alpha_x: float
    regularization: float
    latent_dims: int
    leader_latent_dims: int
    sigma_f_sq: float
    sigma_f_decay: float
    center_forcing: bool
    wmlps_beta: float
    symmetry_tolerance: float
    reuse: bool
    min_ess: float
    explained_variance: float
    pibb_eliteness: float
    pibb_decay: float
    covariance_shrinkage: float


DEFAULT_TYPES = typing.get_type_hints(TaskDefaults)  # field -> int, float or bool: how a YAML value is cast
DEFAULT_FIELDS = frozenset(DEFAULT_TYPES)


def config_path() -> Path:
    """Locate tasks.yaml: $WAM_TASKS_CONFIG, the installed share/wam_dmp_node/config, else the source tree."""
    candidates = []
    if os.environ.get('WAM_TASKS_CONFIG'):
        candidates.append(Path(os.environ['WAM_TASKS_CONFIG']))
    try:
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / CONFIG_NAME)
    except PackageNotFoundError:
        pass
    # A plain checkout (the core runs without ROS): src/wam_dmp_node/config next to the package.
    candidates.append(Path(__file__).resolve().parents[3] / 'config' / CONFIG_NAME)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f'{CONFIG_NAME} not found; looked in: ' + ', '.join(map(str, candidates)))


def load_config(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """Read and minimally check the task YAML."""
    path = Path(path) if path is not None else config_path()
    with open(path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict) or not isinstance(data.get('tasks'), dict):
        raise ValueError(f"{path}: expected a mapping with a 'tasks' section")
    return data


def finite_array(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape``; ValueError naming ``name`` otherwise."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.isfinite(arr).all():
        raise ValueError(f'{name} must be a finite array of shape {shape}, got {np.shape(value)}')
    return arr


def step_indices(value: Any, name: str) -> np.ndarray:
    """``value`` as a non-empty 1-D array of non-negative integer step indices."""
    steps = np.atleast_1d(np.asarray(value))
    if steps.ndim != 1 or steps.size == 0 or not np.issubdtype(steps.dtype, np.integer) or (steps < 0).any():
        raise ValueError(f'{name} must be non-negative integer step indices, got {value!r}')
    return steps.astype(int)


def check_steps(steps: np.ndarray, nt: int, name: str) -> None:
    """ValueError when a step index lies beyond a trajectory of ``nt`` samples."""
    if steps.max() >= nt:
        raise ValueError(f'{name} {steps.tolist()} beyond the trajectory length {nt}')


def task_entry(
    name: str, config: str | os.PathLike | Mapping[str, Any] | None, overrides: Mapping[str, Any]
) -> tuple[str, tuple[str, ...], dict[str, TaskDefaults], dict[str, Any]]:
    """Description, arms, learning defaults per regime and reward parameters of task ``name``.

    ``config`` is a path, a loaded mapping, or None for the installed file;
    ``overrides`` replace learning defaults (TaskDefaults fields) or reward
    parameters by name; unknown names raise ValueError. The ``robot`` regime's
    defaults are the thesis ones with the file's and the task's ``regimes.robot`` blocks on top.
    """
    data = config if isinstance(config, Mapping) else load_config(config)
    entry = data['tasks'].get(name)
    if not isinstance(entry, Mapping):
        raise ValueError(f'task {name!r} is missing from the task configuration')
    merged = {**data.get('defaults', {}), **entry.get('defaults', {})}
    robot = {
        **merged,
        **data.get('regimes', {}).get('robot', {}),
        **entry.get('regimes', {}).get('robot', {}),
    }
    params = dict(entry.get('params', {}))
    for key, value in overrides.items():
        if key in DEFAULT_FIELDS:
            merged[key] = robot[key] = value
        elif key in params:
            params[key] = value
        else:
            raise ValueError(
                f'task {name!r} has no parameter {key!r}; known: {", ".join(sorted(DEFAULT_FIELDS | set(params)))}'
            )
    missing = DEFAULT_FIELDS - set(merged)
    if missing:
        raise ValueError(f'task {name!r} lacks defaults {sorted(missing)}')
    unknown = set(robot) - DEFAULT_FIELDS
    if unknown:
        raise ValueError(f'task {name!r}: unknown robot-regime defaults {sorted(unknown)}')
    defaults = {
        regime: TaskDefaults(**{key: cast(values[key]) for key, cast in DEFAULT_TYPES.items()})
        for regime, values in (('thesis', merged), ('robot', robot))
    }
    arms = tuple(entry.get('arms', ['left']))
    if not arms or any(a not in ARMS for a in arms):
        raise ValueError(f'task {name!r}: arms must be among {ARMS}, got {arms}')
    return str(entry.get('description', '')).strip(), arms, defaults, params
