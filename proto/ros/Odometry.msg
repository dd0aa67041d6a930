# Wheel odometry at a frame: T_odom_base, row-major 4x4 [m].
float64[16] t_odom_base
Time stamp
