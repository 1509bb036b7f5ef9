"""DMPs, REPS with coordination-matrix reduction and bimanual symmetry, recording and replay.

Layout (docs/design.md §2.3, §2.5):

- ``core.learning`` — the algorithms (ROS-free): DMPs, policy search, coordination matrix,
  symmetry, tasks and the episode loop.
- ``core.files`` — MCAP reading and writing, episode folders, demonstration loading, the
  thesis's text format.
- ``core.plots`` — learning curves and the symmetry figure.
- ``ros`` — the ROS boundary: learning-message conversions and the learner's rollout backends.
- ``nodes`` — the executables ``dmp``, ``learner``, ``recorder``, ``replay``.
- ``cli`` — ``wam-learn`` and ``wam-convert-thesis``.
"""
