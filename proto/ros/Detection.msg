# A 2D detector box in pixels (inclusive), class and confidence in [0, 1].
string class_name
int32 x_min
int32 y_min
int32 x_max
int32 y_max
float64 score
