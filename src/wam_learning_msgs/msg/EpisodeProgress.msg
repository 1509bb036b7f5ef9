# Progress of a learning episode, published on /learner/progress after every policy update.

string STATE_RUNNING = "running"
string STATE_SUCCEEDED = "succeeded"
string STATE_FAILED = "failed"
string STATE_CANCELLED = "cancelled"
string STATE_IDLE = "idle"
string STATE_REFUSED = "refused"  # a LearnEpisode goal the learner did not start (in action results only)

builtin_interfaces/Time stamp
string episode_id
uint32 update                  # index of the update just done, 1-based
uint32 num_updates             # total updates of the episode
uint32 rollouts_done           # rollouts evaluated so far (samples and evaluations of the mean)
float64 mean_reward            # reward of the policy mean after this update (the learning curve)
float64 sample_reward_mean     # mean reward of this update's sampled rollouts
float64 sample_reward_std      # standard deviation of those rewards
float64 sample_reward_best     # best of those rewards
uint32 rejected_rollouts       # rollouts rejected this update (NaN reward, invalid or failed execution)
float64 eta                    # REPS temperature eta* (0 for WMLPS)
float64 kl                     # discrete KL divergence of the normalized rollout weights
float64 effective_sample_size  # 1 / sum(p_k^2) of the normalized weights
bool eta_at_bound              # eta* sits at a bound of its search interval
float64 elapsed                # seconds since the episode started
string state                   # one of the STATE_* constants
string message                 # a human-readable note (warnings, failure reason)
