# The learner's decision after an episode (eNAC, paper Schema 1).
std_msgs/Header header

uint32 episode
# theta = [theta1..theta6, theta_p1, theta_p2, theta9] after this episode.
float64[] theta
# Natural gradient w (same order, theta9's entry is the critic weight).
float64[] w
# The change applied to theta (zero when not accepted).
float64[] delta
# The episode's AR as the learner computes it (parameter ar_horizon: over the
# planned length by default, over the steps lasted in the paper's form), and
# the GAR it was compared with (NaN before there is one).
float64 ar
float64 gar
bool accepted
# "accepted", "ar_not_above_gar", "too_few_episodes", "evaluating", ...
string reason
uint32 fisher_rank
float64 fisher_condition
uint32 updates
uint32 consecutive_failures
# Learning on the current task (slope) has stopped, theta is frozen until the
# slope changes: K consecutive evaluations failed AR > GAR (converged), or the
# learner's episode cap was reached.
bool converged
bool episode_cap_reached
