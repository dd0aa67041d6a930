# Same layout as builtin_interfaces/Time: seconds and nanoseconds since the Unix epoch (UTC).
int32 sec
uint32 nanosec
