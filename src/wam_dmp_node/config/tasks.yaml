# Learning tasks (docs/design.md §8): learning defaults and reward parameters per task.
#
# `defaults` applies to every task; a task's own `defaults` block overrides it.
# A zero/empty field of a StartEpisode request (or `wam-learn` option) falls
# back to these values. Time steps are 0-based sample indices into the
# demonstration (the thesis code's MATLAB row n is step n - 1 here).
# Positions are metres in the world frame (= left arm base, docs/design.md §3.2), joints
# in radians. A `demo` of start/goal/duration/dt is the thesis's min-jerk motion;
# optional per-joint `windows` (7 x [start, end] fractions of the motion time)
# and `bumps` (7 excursion heights, rad) give joints different smooth profiles
# (tasks.staggered_min_jerk).

defaults:
  num_updates: 100            # thesis main script: Nupdates = 100
  rollouts_per_update: 75     # thesis: Nk = d*Nf + 5 for one 7-DOF arm
  epsilon: 0.5                # REPS KL bound (thesis `REPS`: Ekl = 0.5)
  sigma0_sq_full: 5000.0      # Sigma_0 = sigma0^2 I on full DMP weights (thesis lambda = 5000)
  sigma0_sq_latent: 1000.0    # Sigma_0 on latent weights (thesis `policyREPS`: 1000*eye(r*Nf))
  num_basis: 10               # N_f (thesis main script)
  alpha_z: 12.0               # thesis main script
  beta_z: 3.0                 # alpha_z / 4, critically damped
  alpha_x: 2.5                # thesis main script
  regularization: 0.1         # Tikhonov lambda of the weight fit (docs/design.md §4.3)
  latent_dims: 2              # r of the coordination matrix (reduction 'coordination')
  leader_latent_dims: 2       # r_l of the leader arm (reduction 'symmetry', docs/design.md §7.3)
  sigma_f_sq: 100.0           # exploration outside span(Omega), docs/design.md §6 (eq 43)
  sigma_f_decay: 0.9          # sigma_f^2 multiplied by this every update
  center_forcing: false       # (44) centring before the SVD; thesis code: off
  wmlps_beta: 1.0             # WMLPS d_k = exp(beta (R_k - max R)), thesis exp(R_k)
  symmetry_tolerance: 0.01    # m RMS: variety fit accepted for symmetric learning
  reuse: false                # re-use the previous update's rollouts by importance weights (docs/design.md §5.4)
  min_ess: 0.25               # ... only while their effective sample size is >= this fraction of them
  explained_variance: 0.0     # > 0: adaptive coordination matrix (docs/design.md §6.2); 0: the thesis's fixed r
  pibb_eliteness: 10.0        # PI^BB h (Stulp & Sigaud 2013: 10)
  pibb_decay: 0.9             # PI^BB exploration decay per update (Sigma <- decay Sigma)
  covariance_shrinkage: 0.0   # REPS/WMLPS: Sigma <- (1 - l) Sigma_weighted + l pibb_decay Sigma_previous

# The robot regime (docs/design.md §12.2): a real arm's budget, at most 240 rollouts. Fields here
# replace the defaults above (a task's own `regimes.robot` block replaces these in turn).
regimes:
  robot:
    rollouts_per_update: 12   # K of the published two-WAM experiment (T-RO 2018): 15 x 12
    num_updates: 20
    reuse: true
    explained_variance: 0.9
    # 12 weighted rollouts cannot estimate a 70-280 square covariance: REPS collapsed onto their
    # span (progress 0.36 of the way at 240 rollouts on via_point tuning variants; 0.89 with 0.9).
    covariance_shrinkage: 0.9

tasks:
  via_point:
    description: >-
      One arm in joint space passes through the joint-space via-point Q1 at
      step t1 with small accelerations (thesis section 4, eq 39).
    arms: [left]
    # latent_dims 2: the via-point offsets differ per joint while the demo
    # moves all joints alike, so r = 1 cannot reach it (docs/design.md §6).
    # sigma0^2 of the robot regime: the best of the grid for plain REPS (and for the
    # coordination matrix's latent weights) on the task family's tuning variants
    # (benchmarks/results/families_tuning.json; docs/design.md §12.2).
    regimes:
      robot:
        sigma0_sq_full: 300.0
        sigma0_sq_latent: 300.0
    params:
      via_point: [0.4, 0.7, 0.5, 0.45, 0.3, 0.6, 0.55]   # thesis Q1
      via_step: 49                # thesis t1 = 50 (MATLAB row 50, t = 0.49 s)
      accel_weight: 1.5e-5        # eq 39: 0.000015 * sum_t ydd^2 per joint
      demo:                       # thesis `min_jerk_trajectory`: 0 -> 1 rad in 1 s
        start: [0, 0, 0, 0, 0, 0, 0]
        goal: [1, 1, 1, 1, 1, 1, 1]
        duration: 1.0
        dt: 0.01

  midpoint_via_points:
    description: >-
      The midpoint of the two flanges passes through Cartesian via-points Qg at
      steps tg (thesis bimanual script, `policy2`/`policyREPS2`). learners
      [left]: the right arm replays its demonstration (as the thesis);
      [left, right]: both arms learn (14 DOF).
    arms: [left, right]
    defaults:
      rollouts_per_update: 72     # thesis bimanual script: Nk = Nf*d + 2
      num_updates: 60
      latent_dims: 4              # thesis bimanual script: r = 4
      # sigma0^2 = 10000 for full and latent weights alike: the best of {1000, 2000,
      # 5000, 10000, 20000, 35000, 50000} both for plain REPS and for coordination
      # r = 4 (both arms learning; median rollouts to reward -0.006 over seeds
      # 100-109, kept apart from the benchmark's 0-9): REPS 1152 at 10000 (1584 at
      # the thesis 5000), coordination 1044 at 10000 (>4320, not reached, at the
      # thesis latent 1000). The thesis's latent 1000 explores each of only r
      # directions with a fifth of the full-weight variance, which alone made
      # coordination 4.6x slower than REPS here. Left arm only (the thesis set-up):
      # 10000 is also REPS's best, coordination's is 20000 (10000 beats 1000).
      sigma0_sq_full: 10000.0
      sigma0_sq_latent: 10000.0
    # sigma0^2 of the robot regime: the best of the grid for plain REPS (and for the
    # coordination matrix's latent weights) on the task family's tuning variants
    # (benchmarks/results/families_tuning.json; docs/design.md §12.2).
    regimes:
      robot:
        sigma0_sq_full: 3000.0
        sigma0_sq_latent: 3000.0
    params:
      learners: [left]
      # Qg = demo midpoint at tg + offsets (0, .08, .05), (.06, .10, .08), (-.05, .06, -.04):
      # off the demonstration so there is something to learn. The thesis's own
      # Qg belong to its recorded FullData demonstration, which is not available
      # (its script shows neither the demo nor where Qg lie relative to it).
      # Reaching the offsets takes coordinated motion of ~4-6 joints (J1, J3, J4
      # of both arms; minimum-norm joint change at each tg has participation
      # ratio 4-6 of 14) in 3 distinct directions: r >= 3, with the demo's own
      # direction r = 4, which is why r = 2 stalls near -0.010.
      # The demo stays min-jerk (all joints on one profile, rank-1 forcing): a
      # multi-profile lift (demo `windows`/`bumps`, see bench_efficiency.py) makes
      # coordination slower, not faster (r = 4: 3132 vs REPS 1080 rollouts to
      # -0.009), because the Omega re-estimate (45) follows the largest forcing
      # terms, i.e. the demo's own principal directions, not the task's.
      via_points:
        - [0.4925, 0.6407, 0.0216]
        - [0.5525, 0.7091, 0.2496]
        - [0.4425, 0.6469, 0.3473]
      via_steps: [20, 50, 80]
      accel_weight: 0.0           # the thesis reward has no acceleration term
      demo: &box_demo             # symmetric two-arm lift, right = mirror_joint_map(left)
        start: [1.15, 0.95, 0.0, 1.9, 0.0, 0.3, 0.0]
        goal: [1.05, 0.45, 0.25, 1.35, 0.3, 0.65, 0.2]
        duration: 1.0
        dt: 0.01

  circle:
    description: >-
      The left flange follows a circle (center, normal, radius): distance cost
      on every step but the last, acceleration penalty after a warm-up step,
      and the path length should match 2 pi R (thesis `rolloutcost`).
    arms: [left]
    defaults:
      num_updates: 60
    params:
      # the demonstration's loop: centroid and plane normal of its flange path,
      # mean radius 0.10 m, length 2 pi x 0.12 m; the target circle is round
      # with R = 0.12 m, so the loop must be reshaped
      center: [0.3673, 0.5721, 0.0432]
      normal: [-0.5403, -0.8414, 0.0119]
      radius: 0.12
      warmup_step: 50             # thesis: acceleration cost for i > 50
      accel_weight: 2.0e-7        # thesis: norm(ydd)^2 / 5000000
      length_weight: 1.0          # thesis: Sc(end) -= |length - 2 pi R|
      demo:                       # closed loop: q = c + a sin(2 pi s) + b (1 - cos(2 pi s)), s min-jerk
        center: [1.0, 0.8, 0.0, 1.6, 0.0, 0.4, 0.0]
        a: [0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        b: [0.0, 0.15, 0.0, 0.0, 0.0, 0.0, 0.0]
        duration: 1.0
        dt: 0.01

  symmetric_via_points:
    description: >-
      Two hands carrying a box: both flanges pass through via-points that are
      mirror images through the cell's symmetry plane x = l1/2, with an
      acceleration penalty (docs/design.md §8). The showcase for symmetric learning (docs/design.md §7.3).
    arms: [left, right]
    defaults:
      rollouts_per_update: 72     # thesis bimanual script: Nk = Nf*d + 2, same for every method
      num_updates: 60
      # Best of {250, 500, 1000, 2000, 5000} for no reduction (median of 5 seeds
      # after 60 updates: -0.040, -0.037, -0.038, -0.040, -0.045); latent: thesis 1000.
      sigma0_sq_full: 1000.0
      latent_dims: 4              # thesis bimanual script: r = 4 for the stacked 14 DOF
      leader_latent_dims: 2       # of {2, 3, 4, 7}: r_l = 2 learns fastest here
    # sigma0^2 of the robot regime: the best of the grid for plain REPS (and for the
    # coordination matrix's latent weights) on the task family's tuning variants
    # (benchmarks/results/families_tuning.json; docs/design.md §12.2).
    regimes:
      robot:
        sigma0_sq_full: 30.0
        sigma0_sq_latent: 30.0
        # symmetric learning alike: 0.79-0.81 of the way at 240 rollouts for sigma0^2 3-100
    params:
      # left via-points = left demo flange at via_steps + offsets (.04, .08, .06),
      # (.05, .10, .08), (.03, .06, -.04); the right ones are their mirror images.
      left_via_points:
        - [0.2895, 0.6486, 0.0500]
        - [0.2992, 0.7091, 0.2496]
        - [0.2525, 0.6525, 0.3254]
      via_steps: [25, 50, 75]
      accel_weight: 1.5e-5        # as eq 39, per joint, averaged over both arms
      demo: *box_demo
