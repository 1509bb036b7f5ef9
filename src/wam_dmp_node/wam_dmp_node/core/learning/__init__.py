"""Learning from one demonstration: DMPs, REPS/WMLPS, coordination matrix, bimanual symmetry.

ROS-free and vectorized over rollouts; the equations are in docs/design.md §4–8 with their papers.

Notation (docs/design.md, the thesis):

==============  =============================================================================
y, ẏ, ÿ         joint positions, velocities, accelerations of the demonstration (Nt, d)
x               phase of the canonical system, ẋ = −α_x x / τ
h(x)            normalized Gaussian basis, H (Nt, Nf) its samples
w, θ            DMP weights (d·Nf,) in joint space; θ latent weights (r·Nf,) under Ω
f               forcing term, f = H w (per joint), or Ω (I_r ⊗ hᵀ) θ with the coordination matrix
α_z, β_z, α_x   DMP gains; τ the duration
Ω               coordination matrix (d, r), orthonormal columns, r latent dimensions
μ, Σ            mean and covariance of the Gaussian search distribution over θ
ε, η            REPS KL bound and temperature
K, R_k, d_k     rollouts per update, their rewards and weights
V = {A p = b}   mirror variety of the two hands (plane, line, point) or a translation c
==============  =============================================================================
"""

from .backend import KINEMATIC, Backend, KinematicBackend
from .coordination import ExplorationSchedule, init_coordination, latent_weights, project, projection_matrix, reestimate
from .demonstration import Demonstration, from_positions, min_jerk_demonstration, resample
from .dmp import DmpConfig, DmpModel, Rollouts, basis_matrix, fit_dmp, target_forcing
from .episode import Batch, Episode
from .episode_config import ALGORITHMS, REDUCTIONS, EpisodeConfig, UpdateRecord
from .parameters import DmpParameterSet, fit_parameters, parameters_of
from .policy import GaussianPolicy, UpdateInfo, repair_spd, reps_dual, reps_weights, wmlps_weights
from .symmetry import FollowerMap, Variety, choose_variety, fit_all, fit_variety
from .tasks import TASKS, Task, get_task

__all__ = [
    'ALGORITHMS',
    'REDUCTIONS',
    'KINEMATIC',
    'TASKS',
    'Backend',
    'Batch',
    'Demonstration',
    'DmpConfig',
    'DmpModel',
    'DmpParameterSet',
    'Episode',
    'EpisodeConfig',
    'ExplorationSchedule',
    'FollowerMap',
    'GaussianPolicy',
    'KinematicBackend',
    'Rollouts',
    'Task',
    'UpdateInfo',
    'UpdateRecord',
    'Variety',
    'basis_matrix',
    'choose_variety',
    'fit_all',
    'fit_dmp',
    'fit_parameters',
    'fit_variety',
    'from_positions',
    'get_task',
    'init_coordination',
    'latent_weights',
    'min_jerk_demonstration',
    'parameters_of',
    'project',
    'projection_matrix',
    'reestimate',
    'repair_spd',
    'reps_dual',
    'reps_weights',
    'resample',
    'target_forcing',
    'wmlps_weights',
]
