# End-of-episode summary from the stability indicator.
std_msgs/Header header

uint32 episode
# The attempt of the episode (EpisodeEvent.attempt) this summarises.
uint32 attempt
uint32 steps
# Mean immediate reward per control step over the steps the episode lasted
# (the paper's AR). The learner's AR (PolicyUpdate.ar) averages over the
# planned length instead when its ar_horizon is "planned", the default.
float64 ar
# Discounted return R = sum gamma^l r_l.
float64 discounted_return
# Mean of r_acc (the stability term).
float64 mean_stability
float64 mean_r_height
float64 mean_r_distance
# Distance walked along the slope (m) at the end of the episode.
float64 distance
bool fell
string fall_reason
# The immediate reward r of every step, in step order (steps entries): the
# learner's return comes from here, so it needs no per-step reward sample.
# 8 bytes a step: 24 KB for a 30 s episode, 2.9 MB for the longest (3600 s).
float64[] rewards
