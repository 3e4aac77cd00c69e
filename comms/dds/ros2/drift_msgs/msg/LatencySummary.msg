# A latency distribution over driftd's run so far (nanoseconds).
uint64 count
int64 p50_ns
int64 p99_ns
int64 max_ns
