"""Batch DMP rollout generation vs movement_primitives' DMP (docs/design.md §12, first row).

K = 75 rollouts of a d = 7, N_f = 10, Nt = 100 DMP (the via_point setting):
`DmpModel.integrate` on the whole batch against `movement_primitives.dmp.DMP`
with its weights set per rollout and integrated open loop, both timed in
this process (best of several repeats, time.perf_counter). Target: >= 50x.
Writes benchmarks/results/dmp_rollouts.json.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
try:
    from wam_dmp_node.core.learning.demonstration import min_jerk_demonstration
except ImportError:  # plain checkout without the workspace overlay
    sys.path.insert(0, str(ROOT / 'src' / 'wam_dmp_node'))
    from wam_dmp_node.core.learning.demonstration import min_jerk_demonstration
from wam_dmp_node.core.learning.dmp import DmpConfig, fit_dmp

K, D, NF = 75, 7, 10
SIGMA0_SQ = 5000.0  # thesis σ0² for full weights (docs/design.md §5)
RESULTS = ROOT / 'benchmarks' / 'results' / 'dmp_rollouts.json'


def best_of(fn, repeats: int) -> float:
    """Best wall time of `repeats` calls, in seconds."""
    best = float('inf')
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def run(repeats_ours: int = 200, repeats_peer: int = 5, seed: int = 0) -> dict:
    """Time both implementations on the same 75 parameter vectors; returns the figures."""
    try:
        import movement_primitives
        from movement_primitives.dmp import DMP
        from movement_primitives.dmp._dmp import DEFAULT_DMP_STEP_FUNCTION
    except ImportError as exc:  # movement_primitives.dmp imports pytransform3d at package import
        raise RuntimeError(f'baseline unavailable: {exc} (movement_primitives.dmp needs pytransform3d)') from exc

    demo = min_jerk_demonstration(np.zeros(D), np.ones(D), duration=1.0, dt=0.01)
    model = fit_dmp(demo, DmpConfig(num_basis=NF))
    rng = np.random.default_rng(seed)
    thetas = model.theta0 + np.sqrt(SIGMA0_SQ) * rng.standard_normal((K, model.num_params))

    ours = best_of(lambda: model.integrate(thetas), repeats_ours)
    ours_forcing = best_of(lambda: model.integrate_forcing(model.forcing(thetas)), repeats_ours)

    # Same horizon (Nt samples at dt), gains and weight layout (d blocks of Nf).
    peer = DMP(
        n_dims=D,
        execution_time=(demo.num_steps - 1) * demo.dt,
        dt=demo.dt,
        n_weights_per_dim=NF,
        alpha_y=model.config.alpha_z,
        beta_y=model.config.beta_z,
    )
    peer.imitate(demo.t, demo.positions)
    peer.configure(start_y=demo.positions[0], goal_y=demo.positions[-1])

    def peer_rollouts(step_function: str) -> None:
        for theta in thetas:
            peer.set_weights(theta)
            _, y = peer.open_loop(step_function=step_function)
            assert y.shape == (demo.num_steps, D)

    peer_default = best_of(lambda: peer_rollouts(DEFAULT_DMP_STEP_FUNCTION), repeats_peer)
    peer_euler = best_of(
        lambda: peer_rollouts('euler-cython' if 'cython' in DEFAULT_DMP_STEP_FUNCTION else 'euler'), repeats_peer
    )

    return {
        'K': K,
        'd': D,
        'num_basis': NF,
        'num_steps': demo.num_steps,
        'ours_integrate_ms': ours * 1e3,
        'ours_forcing_then_integrate_ms': ours_forcing * 1e3,
        'movement_primitives_version': movement_primitives.__version__,
        'movement_primitives_step_function': DEFAULT_DMP_STEP_FUNCTION,
        'movement_primitives_ms': peer_default * 1e3,
        'movement_primitives_euler_ms': peer_euler * 1e3,
        'speedup': peer_default / ours,
        'speedup_vs_euler': peer_euler / ours,
        'target_speedup': 50.0,
        'meets_target': bool(peer_default / ours >= 50.0),
    }


def main() -> None:
    figures = run()
    print(f'batch DMP rollouts, K={K}, d={D}, Nf={NF}, Nt={figures["num_steps"]}')
    print(f'  ours, integrate(theta):           {figures["ours_integrate_ms"]:8.3f} ms')
    print(f'  ours, integrate_forcing(forcing): {figures["ours_forcing_then_integrate_ms"]:8.3f} ms')
    print(
        f'  movement_primitives {figures["movement_primitives_version"]} '
        f'({figures["movement_primitives_step_function"]}): {figures["movement_primitives_ms"]:8.2f} ms'
    )
    print(f'  movement_primitives (euler):      {figures["movement_primitives_euler_ms"]:8.2f} ms')
    print(f'  speedup: {figures["speedup"]:.0f}x (target >= 50x), vs its Euler: {figures["speedup_vs_euler"]:.0f}x')
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(figures, indent=2) + '\n')
    print(f'  wrote {RESULTS.relative_to(ROOT)}')


if __name__ == '__main__':
    main()
