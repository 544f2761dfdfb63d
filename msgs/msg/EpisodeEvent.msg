# Episode lifecycle, announced by the supervisor (transient local, so a late
# node learns the current episode).
std_msgs/Header header

uint8 PHASE_START = 0
uint8 PHASE_END = 1
uint8 PHASE_ABORT = 2

string run_id
uint32 episode
# Counts the runs of this episode: a retry after an abort is the next attempt.
uint32 attempt
uint64 seed
uint8 phase
# Ground slope (rad, positive = uphill) and friction coefficient.
float64 slope
float64 friction
# Episode length limit in control steps.
uint32 max_steps
# At PHASE_END/PHASE_ABORT: "time_limit", "fell:<rule>" (the indicator's
# fall_reason, e.g. "fell:acc_x"), or why it was aborted.
string end_reason
uint32 steps
