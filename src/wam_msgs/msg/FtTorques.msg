int32[] torque
