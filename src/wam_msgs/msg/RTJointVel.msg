float32[] velocities
