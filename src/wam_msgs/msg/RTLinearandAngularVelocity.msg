#Linear Velocity is in m/s and Angular Velocity is in rad/s
std_msgs/Header header
float64[3] linear_velocity_direction
float64[3] angular_velocity_direction
float64 linear_velocity_magnitude
float64 angular_velocity_magnitude

