wam_msgs/TactilePressure[] tactile_pressures
