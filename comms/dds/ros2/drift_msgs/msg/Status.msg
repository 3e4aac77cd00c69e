# driftd's status, published on rt/drift/status (ROS topic /drift/status) once per
# telemetry.dds period. The same counters as key/values: /diagnostics.
uint8 RUNNING=0
uint8 SAFE_STATE=1
uint8 LATCHED_FAULT=2

std_msgs/Header header          # stamp: wall clock at publication; frame_id: robot name
uint64 step                     # executor action step
uint64 chunk_seq                # seq of the chunk being executed
uint32 epoch                    # queue epoch
float64 measured_delay_steps    # k_adopt - obs_step of the last adopted chunk
LatencySummary tick_jitter      # executor wake-up lateness
LatencySummary hal_round_trip   # command -> state round trip, where the HAL measures it
uint64 overruns
uint64 underruns
uint64 hal_stale_events
uint8 fault_state               # RUNNING, SAFE_STATE or LATCHED_FAULT
string<=128 fault_reason        # "none", "estop", "hal_stale", ...
