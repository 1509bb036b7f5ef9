geometry_msgs/Quaternion  orientation
float32[]          positions
float32[]          velocities

