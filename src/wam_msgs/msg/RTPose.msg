float32[3] position
float32[4] orientation
float32[3] pos_rate_limits
float32[4] ortn_rate_limits
