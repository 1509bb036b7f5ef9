# Final result of a learning episode, published latched (transient local) on /learner/episode_result.

builtin_interfaces/Time stamp
string episode_id
string state                   # succeeded | failed | cancelled, or refused for a LearnEpisode goal not started (EpisodeProgress.STATE_*)
string message                 # why it ended
string task
string algorithm               # reps | wmlps | pi-bb | cma-es
string reduction               # none | coordination | symmetry
string backend                 # kinematic | sim | robot
uint32 updates_done
uint32 rollouts_done
float64 demo_time_scale        # uniform slow-down applied to the demonstration before the fit (1 = none)
float64 initial_reward         # reward of the demonstration (policy mean before learning)
float64 final_reward           # reward of the policy mean after the last update
float64[] mean_rewards         # reward of the mean after each update (the learning curve)
string output_dir              # folder with config, checkpoints, curves, learned parameters and motion
DmpParameters[] learned        # learned DMP parameters, one per learning arm
string[] learned_arms          # arm name of each entry of learned
