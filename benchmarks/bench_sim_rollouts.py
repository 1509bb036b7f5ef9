"""Sim bridge fast rollouts vs bare stepSimulation of the same two-arm model (docs/design.md §12: ratio >= 0.8).

75 one-second two-arm rollouts run through the rollout engine (core.rollouts.RolloutEngine,
the code behind /sim_bridge/execute_rollouts: validation, interpolation, inverse-dynamics
feed-forward, PD, logging, resampling) and, in the same process and world, the same number of
physics steps by bare ``stepSimulation``. Prints both physics step rates and their ratio and
writes benchmarks/results/sim_rollouts.json.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ('wam_dmp_node', 'wam_sim_bridge'):
    if str(ROOT / 'src' / pkg) not in sys.path:
        sys.path.append(str(ROOT / 'src' / pkg))

from wam_cell_description import kinematics as kin  # noqa: E402
from wam_sim_bridge.core.rollouts import ArmCommand, RolloutEngine  # noqa: E402

RESULTS = ROOT / 'benchmarks' / 'results'


def _batch(k: int, rng: np.random.Generator) -> list[dict]:
    """K smooth 1 s rollouts (100 points) around a mirrored pair of poses, as the learner sends."""
    t = np.linspace(0.0, 1.0, 101)
    s = t**3 * (10 - 15 * t + 6 * t**2)
    q_left = np.array([1.2, 0.5, 0.2, 1.5, 0.1, 0.2, 0.1])
    out = []
    for _ in range(k):
        amp = rng.uniform(-0.3, 0.3, 7) * np.minimum(1.0, kin.VELOCITY_LIMITS / 0.75)
        left = q_left + np.outer(s, amp)
        right = kin.mirror_joint_map(left)
        out.append({'left': ArmCommand(kin.JOINT_NAMES, t, left), 'right': ArmCommand(kin.JOINT_NAMES, t, right)})
    return out


def run(rollouts: int = 75, repeats: int = 3) -> dict:
    """Best-of-``repeats`` rates of the engine and of bare stepping; returns the figures."""
    engine = RolloutEngine()
    try:
        batch = _batch(rollouts, np.random.default_rng(0))
        engine.run(batch[:2], 0.01)  # warm-up
        engine_rates, bare_rates, rms = [], [], []
        client = engine.world.client
        for _ in range(repeats):
            steps0 = engine.steps
            t0 = time.perf_counter()
            results = engine.run(batch, 0.01)
            elapsed = time.perf_counter() - t0
            physics_steps = engine.steps - steps0
            engine_rates.append(physics_steps / elapsed)
            rms.append(max(r.tracking_rms for r in results))
            calls = physics_steps // engine.world.substeps
            t0 = time.perf_counter()
            for _ in range(calls):
                client.stepSimulation()
            bare_rates.append(physics_steps / (time.perf_counter() - t0))
        assert all(r.valid for r in results)
    finally:
        engine.close()
    engine_rate, bare_rate = max(engine_rates), max(bare_rates)
    return {
        'rollouts': rollouts,
        'rollout_seconds': 1.0,
        'physics_rate_hz': 1.0 / engine.world.time_step,
        'control_rate_hz': 1.0 / engine.world.control_period,
        'engine_physics_steps_per_s': engine_rate,
        'bare_physics_steps_per_s': bare_rate,
        'ratio': engine_rate / bare_rate,
        'target_ratio': 0.8,
        'real_time_factor': engine_rate * engine.world.time_step,
        'max_tracking_rms_rad': max(rms),
    }


def main() -> int:
    result = run()
    print(
        f'rollout engine: {result["engine_physics_steps_per_s"]:.0f} physics steps/s '
        f'({result["real_time_factor"]:.1f}x real time, max tracking RMS {result["max_tracking_rms_rad"]:.2e} rad)'
    )
    print(f'bare stepSimulation: {result["bare_physics_steps_per_s"]:.0f} physics steps/s')
    print(f'ratio {result["ratio"]:.3f} (target >= {result["target_ratio"]})')
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / 'sim_rollouts.json').write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
