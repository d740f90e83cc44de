# How far position, velocity and acceleration may be from their set points. 0: unspecified (the
# controller's default stays); -1: erased (no limit, even where there was a default).

string name
float64 position  # rad or m
float64 velocity  # rad/s or m/s
float64 acceleration  # rad/s^2 or m/s^2
